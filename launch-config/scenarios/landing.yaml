# Flagging scenario "landing": the low burst of `parachute-open.yaml` flown to the ground and
# a minute on it. The model ends the radio's descent at touchdown by setting it at rest on the
# ground, so the truth holds no impact spike at the touchdown frame (a real sonde's impact is
# not modelled; the line and the parachute come down beside it on the ground contact), and the
# sonde then lies still (specific force 1 g, below the limit). The exceedances are the burst's and the opening's (frames 475-477).
# A good flagger flags those and nothing on the ground; flags at the touchdown frame are
# false positives against this truth.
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
