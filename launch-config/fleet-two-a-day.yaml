# A fleet: two launches a day (11:30 and 23:30 UTC) from three Finnish stations, each sonde a
# node of its own (/<station>/launch_<day>_<time>) with its own serial and frequency, flown
# on the default launch config. `sondetwin run launch-config/fleet-two-a-day.yaml`.
fleet:
  base: default.yaml
  schedule:
    stations:
      - {name: jokioinen, latitude_deg: 60.8108, longitude_deg: 23.4980, altitude_m: 104.0}
      - {name: sodankyla, latitude_deg: 67.3668, longitude_deg: 26.6290, altitude_m: 179.0}
      - {name: kuopio, latitude_deg: 62.8920, longitude_deg: 27.6340, altitude_m: 100.0}
    times_utc: ["11:30", "23:30"]
    first_day: 2026-12-17
    days: 1
    serial_base: 3000000
