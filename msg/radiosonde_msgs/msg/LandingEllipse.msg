# A confidence ellipse of predicted landing points (bivariate normal law of the ensemble).
float64 probability             # share of landings expected inside, e.g. 0.95
float64 semi_major_m
float64 semi_minor_m
float64 major_axis_bearing_deg  # clockwise from north, in [0, 180)
float64 half_extent_lat_deg     # half the ellipse's extent in latitude
float64 half_extent_lon_deg     # half the ellipse's extent in longitude
