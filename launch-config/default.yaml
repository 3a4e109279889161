# A realistic whole flight: a 600 g latex balloon filled with hydrogen (650 g nozzle lift, the
# latex film's superpressure on), a 50 m string paid out from an unwinder, an RS41-like radio;
# it climbs at 4.2-6.8 m/s and bursts at about 34 km. Every key not written here takes its
# documented default (see README "Launch configs"); `sondetwin simulate --set key=value`
# overrides any of them, e.g. `--set flight.balloon.model.gas.film.model=none`.
radiosonde_twin:
  ros__parameters:
    seed: 1                      # the one seed of the run: gusts, sensor noise
    launch:
      latitude_deg: 60.8108      # Jokioinen observatory (WGS84)
      longitude_deg: 23.4980
      altitude_m: 104.0          # ellipsoidal height of the launch point
      time: now                  # or an RFC 3339 UTC time, e.g. 2026-06-01T11:30:00Z
    flight:
      wind:
        kind: default            # boundary layer + jet stream aloft
        gusts: {enabled: true, sigma_mps: 0.3}
    downlink:
      serial: S2000001
      tx_frequency_mhz: 402.5
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    outputs: {state_rate_hz: 10.0, accel_sample_rate_hz: 50.0}
    node:
      namespace: /radiosonde
      speed: "1.0"               # real time; a factor (10, 100) or max
    transports:
      dds: {enabled: true, localhost_only: true}
      zenoh: {enabled: true}   # router on 7447 if one runs, else hosts 7447
    record: {enabled: true, dir: runs, flush_interval_s: 5.0}
