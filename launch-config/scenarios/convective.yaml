# Flagging scenario "convective": strong convective turbulence from the ground up (vertical air
# motion of 2.5 m/s rms, horizontal gusts of 3 m/s rms on a short 30 m Dryden scale), the air
# of a thunderstorm's updraft region (radiosondes then read above 5 g; Marlton et al. 2015).
# The radio's specific force crosses 2 g in bursts from the release on. The window is the
# first 10 s: in this air the short, jerked line keeps the solver at millisecond slabs (a
# real-time factor near 0.5, against 50 in calm air), and over longer windows peaks within a
# hair of the limit come and go with the step. A good flagger flags the exceeded seconds.
radiosonde_twin:
  ros__parameters:
    seed: 13
    launch: {time: "2026-06-01T11:30:00Z"}
    flight:
      wind:
        kind: default
        gusts: {enabled: true, sigma_mps: 3.0, length_scale_m: 30.0}
        vertical:
          enabled: true
          turbulence_altitudes_m: [0.0, 20000.0]
          turbulence_sigma_mps: [2.5, 2.5]
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 10.0}
