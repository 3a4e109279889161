# Flagging scenario "line break": a failure. In calm, smooth air the line breaks at the radio's
# attachment (element 0, the lowest of 20) at t = 120.5 s, about 600 m up, the string long
# deployed. From then on the radio falls free (the freed balloon rises away with the whole
# line), reaches its terminal speed of about 11.5 m/s within seconds and lands at it about a
# minute later (t ≈ 180 s), then lies on the ground for 10 s.
# What the truth marks: at the break the specific force (what an accelerometer reads) drops
# from 1 g to the drag alone, near 0, and climbs back to 1 g as the drag grows to the weight:
# never above its 2 g limit. The kinematic acceleration jumps from near 0 to g plus the drag
# of the radio's last climb (1.23 g): above its 1 g limit for the half second until the radio
# stops rising, so the break's frame (121) is exceeded on the kinematic quantity only; then g
# minus a growing drag, under the limit. The other exceeded frames are the first frame and
# the unwinder's stop (frames 48-50). A good flagger flags the break's frame on the kinematic
# quantity and does not flag the free fall on the specific force, though a ground station
# sees the radio accelerate at nearly g for seconds; the landing at free-fall speed, as the
# twin models it, stops the radio within the touchdown's step and is no exceedance.
# (A break in mid-line instead leaves line above the falling radio that streams, slackens and
# snatches it again and again: tens of exceeded frames that depend on the step.)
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
      failure: {line_break_at_s: 120.5, line_break_element: 0}
    downlink: {after_landing_s: 10.0}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 600.0}
