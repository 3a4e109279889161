# A realistic whole flight, balloon-parachute-line-radio: a 600 g latex balloon filled with
# hydrogen as launch crews fill it (1.12 kg nozzle lift for a 0.25 kg payload, the latex film's
# superpressure on), a 50 m string paid out from an unwinder, an RS41-like radio and a 0.35 m
# parachute packed under the balloon. It climbs to burst, falls, the parachute opens, the
# radio lands and transmits for downlink.after_landing_s (300 s). Every key not written here
# takes its documented default (see README "Launch configs"); `sondetwin simulate --set
# key=value` overrides any of them, e.g. `--set flight.balloon.model.gas.film.model=none`.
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
        # The motion real telemetry shows, calibrated with `sondetwin compare` on the three
        # shared RS41 flights: anisotropic gusts carried by the wind (vertical rms 0.4 of the
        # horizontal, weaker in the stratosphere: 0.3 of it above 25 km), vertical air motion
        # by height (strongest about the jet and the tropopause, 9-20 km), and the balloon's
        # wake (below).
        gusts: {enabled: true, sigma_mps: 1.5, vertical_ratio: 0.4, aloft_ratio: 0.3}
        vertical:
          enabled: true
          turbulence_altitudes_m: [0, 1500, 3000, 9000, 12000, 16000, 20000, 35000]
          turbulence_sigma_mps: [0.6, 0.6, 0.35, 0.55, 0.85, 0.75, 0.7, 0.55]
      balloon:
        wake: {enabled: true, lift_coefficient: 0.25, drag_fluctuation_ratio: 0.65}
        # Latex of shear modulus 1 MPa, the stiff end of natural rubber's 0.3-1 MPa: the film
        # is at -50 to -60 C aloft, near latex's glass transition (about -70 C), where it is
        # stiffer than at room temperature. Its superpressure, a growing share of the falling
        # air pressure, keeps the stratospheric climb as flat as the shared flights' (6.9 m/s
        # at 25-30 km against 7.7 with 0.5 MPa).
        model: {gas: {film: {shear_modulus_pa: 1.0e6}}}
    downlink:
      serial: auto               # a fresh serial per run (seed + launch second); or e.g. S2000001
      tx_frequency_mhz: 402.5
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    outputs: {state_rate_hz: 10.0, accel_sample_rate_hz: 50.0}
    node:
      namespace: /radiosonde
      speed: "1.0"               # real time; a factor (10, 100) or max
    transports:
      dds: {enabled: true, localhost_only: true}
      zenoh: {enabled: true}   # router on 7447 if one runs, else hosts 7447
    record: {enabled: true, dir: runs, flush_interval_s: 0.5, part_after_s: 14400}
    # Landing prediction while flying, on the `prediction` topic: 8 members from the flight's
    # state every 600 s of flight and right after burst, on one thread at the lowest priority.
    prediction: {enabled: true, interval_s: 600, runs: 8}
