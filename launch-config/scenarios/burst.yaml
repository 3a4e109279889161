# Flagging scenario "burst": a balloon that bursts low (1.55 m burst diameter, about 2 km) in
# calm air, without a parachute. The gas leaves at once, the remnant and the radio fall from
# rest and the line, slack in the first second, snatches the radio: the largest accelerations
# of a flight, tens of g for a fraction of a second. A good flagger flags the burst's frames
# and the snatch (within a few frames of the burst event) and the free-fall seconds, whose
# specific force drops towards 0 (below the limit: not flagged by truth).
radiosonde_twin:
  ros__parameters:
    seed: 14
    launch: {time: "2026-06-01T11:30:00Z"}
    flight:
      wind:
        kind: calm
        gusts: {enabled: false}
        vertical: {enabled: false}
      balloon:
        wake: {enabled: false}
        model: {gas: {burst_diameter_m: 1.55}}
      parachute: null
    downlink: {after_landing_s: 10.0}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 500.0}
