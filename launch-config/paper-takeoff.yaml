# The first two minutes after take-off as in Freund & Reivinen's Figures 4–5: the paper's wind
# polynomial (15) with gusts, a 30 m string unrolled at 0.5 m/s from 3 m.
# Wind (15) holds only in the first kilometre; above 1000 m it is held at its 1000 m value.
radiosonde_twin:
  ros__parameters:
    seed: 7
    flight:
      wind:
        kind: paper
        gusts: {enabled: true}
      # The paper's elastic string, without the default line's material damping.
      string: {full_length_m: 30.0, initial_length_m: 3.0, payout_speed_mps: 0.5, axial_damping_s: 0.0}
      # The train these scenarios were validated with: balloon-line-radio, no parachute, the
      # slower 0.65 kg nozzle lift.
      parachute: null
      balloon: {model: {gas: {fill: {nozzle_lift_kg: 0.65}}}}
    node: {duration_s: 120.0}
