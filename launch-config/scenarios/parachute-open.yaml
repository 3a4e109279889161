# Flagging scenario "parachute opening": the low burst of `burst.yaml` with a large, fast
# canopy (0.8 m, C_D 1.2, open after 1.5 canopy diameters of travel). Its opening shock jerks
# the line a second or two after the burst, a second spike after the burst's own; a good
# flagger flags both.
radiosonde_twin:
  ros__parameters:
    seed: 15
    launch: {time: "2026-06-01T11:30:00Z"}
    flight:
      wind:
        kind: calm
        gusts: {enabled: false}
        vertical: {enabled: false}
      balloon:
        wake: {enabled: false}
        model: {gas: {burst_diameter_m: 1.55}}
      parachute: {canopy_diameter_m: 0.8, drag_coefficient: 1.2, inflation_diameters: 1.5}
    downlink: {after_landing_s: 10.0}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 500.0}
