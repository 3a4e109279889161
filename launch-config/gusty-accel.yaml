# A gusty launch for testing acceleration-limit flagging downstream: the default flight with
# strong gusts (σ = 1.8 m/s per component, Dryden L = 100 m) on a 50 m string. The radio's
# specific force exceeds the 2 g limit at some intervals (release, the unwinder stopping) and
# not at others; the frames' flags and the `events` topic carry the ground truth.
radiosonde_twin:
  ros__parameters:
    seed: 7
    flight:
      wind:
        kind: default
        gusts: {enabled: true, sigma_mps: 1.8, length_scale_m: 100.0}
      string: {full_length_m: 50.0}
      # The train these scenarios were validated with: balloon-line-radio, no parachute, the
      # slower 0.65 kg nozzle lift.
      parachute: null
      balloon: {model: {gas: {fill: {nozzle_lift_kg: 0.65}}}}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 600.0}
