# Flagging scenario "release": the first 36 s of a launch whose unwinder pays out fast
# (2 m/s) and stops hard after 50 m. The radio is jerked off the ground and snatched when the
# line comes taut at the unwinder's stop (t = 23.5 s): short spikes of specific force well
# above 2 g (near 6 g) in frames 24-25. A good flagger flags those seconds and the ones right
# after the stop. The window ends there: later the radio swings on the full line in the gusts
# with peaks within a few per cent of 2 g that come and go with the solver step (at 0.1 s
# against 0.05 s the flights differ there), no physical cause a flagger could be held to.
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
    node: {duration_s: 36.0}
