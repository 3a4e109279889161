# Flagging scenario "landing": the low burst of `parachute-open.yaml` flown to the ground and
# a minute on it. The touchdown stops the radio from its descent rate within a step; the
# landing's frames carry a spike, and the sonde then lies still (specific force 1 g, below the
# limit). A good flagger flags the burst, the opening and the touchdown, and nothing on the
# ground.
radiosonde_twin:
  ros__parameters:
    seed: 16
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
    downlink: {after_landing_s: 60.0}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
