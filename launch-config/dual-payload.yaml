# A dual payload as ozone soundings fly it, balloon-parachute-line-payload-line-radio: a
# 1200 g hydrogen balloon, the parachute packed under it, a 30 m line paid out from the
# unwinder, an ECC ozonesonde in its box (a passive payload: 0.45 kg with drag), a 5 m line,
# and the RS41-like radio that sends the telemetry. The train is written as a list of parts,
# top to bottom (README "The train as a list of parts"); every key not written here takes its
# documented default.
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
      train:
        - balloon:
            model: {gas: {balloon_mass_kg: 1.2, fill: {nozzle_lift_kg: 1.75}}}
        - parachute: {canopy_diameter_m: 0.5}
        - line:
            length_m: 30.0
            elements: 12
            unwinder: {initial_length_m: 3.0, payout_speed_mps: 1.0, mass_kg: 0.03}
        - payload: {mass_kg: 0.45, drag_area_m2: 0.04, volume_m3: 0.008}
        - line: {length_m: 5.0, elements: 4}
        - radio: {}
    downlink:
      serial: S2000003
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
