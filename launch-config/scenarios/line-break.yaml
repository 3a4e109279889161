# Flagging scenario "line break": a failure. In calm, smooth air the line breaks in its middle
# (element 10 of 20) at t = 120.5 s, 600 m up, the string long deployed. From then on the
# radio and the lower 25 m of line fall free (the freed balloon rises away with the rest) and
# reach their terminal speed of about 12 m/s within seconds, land about a minute later and
# lie on the ground.
# What the truth marks: at the break the specific force (what an accelerometer reads) drops
# from 1 g to the drag alone, near 0 (below the 2 g limit: not exceeded), while the kinematic
# acceleration jumps from near 0 to g plus the drag of the radio's remaining climb: above the
# 1 g kinematic limit for the fraction of a second until the radio stops rising, then g minus
# a growing drag, just under it. A good flagger flags the break's frame on the kinematic
# quantity, does not flag the free fall's seconds on the specific force though the radio is in
# free fall (a flagger on |a − g| > limit misses nothing there; one on |a| must not fire on the
# whole fall), and treats the landing at free-fall speed as the twin models it: the radio
# stops within the touchdown's step and lies still (specific force 1 g, kinematic 0).
radiosonde_twin:
  ros__parameters:
    seed: 17
    launch: {time: "2026-06-01T11:30:00Z"}
    flight:
      wind:
        kind: calm
        gusts: {enabled: false}
        vertical: {enabled: false}
      balloon:
        wake: {enabled: false}
      failure: {line_break_at_s: 120.5, line_break_element: 10}
    downlink: {after_landing_s: 10.0}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 600.0}
