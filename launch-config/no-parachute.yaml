# The default flight without a parachute: balloon-line-radio. After the burst only the
# balloon's remnant (and the radio's own drag) slows the fall, so it comes down faster than
# default.yaml. Every key not written here takes its documented default (README "Launch
# configs").
radiosonde_twin:
  ros__parameters:
    seed: 1
    launch:
      latitude_deg: 60.8108      # Jokioinen observatory (WGS84)
      longitude_deg: 23.4980
      altitude_m: 104.0
      time: now
    flight:
      wind:
        kind: default
        gusts: {enabled: true, sigma_mps: 0.3}
      parachute: null            # no parachute in the train
    downlink:
      serial: S2000002
      tx_frequency_mhz: 402.5
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    outputs: {state_rate_hz: 10.0, accel_sample_rate_hz: 50.0}
    node:
      namespace: /radiosonde
      speed: "1.0"
    transports:
      dds: {enabled: true, localhost_only: true}
      zenoh: {enabled: true}   # router on 7447 if one runs, else hosts 7447
    record: {enabled: true, dir: runs, flush_interval_s: 0.5}
