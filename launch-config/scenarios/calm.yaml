# Flagging scenario "calm": the default train in still, smooth air (no gusts, no vertical air
# motion, no balloon wake) for the first 3 minutes. Only the release and the unwinder's
# stop move the radio; a good flagger flags whatever the truth marks there and nothing after
# the pendulum has settled (about 2 min in).
radiosonde_twin:
  ros__parameters:
    seed: 11
    launch: {time: "2026-06-01T11:30:00Z"}
    flight:
      wind:
        kind: calm
        gusts: {enabled: false}
        vertical: {enabled: false}
      balloon:
        wake: {enabled: false}
    accel_flag: {limit: 2.0, unit: g, quantity: specific_force}
    node: {duration_s: 180.0}
