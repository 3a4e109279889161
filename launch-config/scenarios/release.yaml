# Flagging scenario "release": the first two minutes of a launch whose unwinder pays out fast
# (2 m/s) and stops hard after 50 m. The radio is jerked off the ground and snatched when the
# line comes taut at the unwinder's stop: short spikes of specific force well above 2 g within
# the first 30 s. A good flagger flags those seconds and the ones right after the stop.
radiosonde_twin:
  ros__parameters:
    seed: 12
    launch: {time: "2026-06-01T11:30:00Z"}
    flight:
      wind:
        kind: default
        gusts: {enabled: true, sigma_mps: 1.0}
      string: {full_length_m: 50.0, payout_speed_mps: 2.0}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 120.0}
