# Where the sonde will burst and land, from an ensemble of flights started at the state of
# header.stamp. Figures of a quantity no member reached are NaN.
std_msgs/Header header
float64 start_time_s             # simulation time the members started from
uint32 members
uint32 landed                    # members that landed within the prediction's horizon
bool burst_ahead                 # false once the flight has burst: the burst figures are NaN
float64 burst_altitude_mean_m    # above the launch point
float64 burst_altitude_sd_m
float64 burst_time_mean_s        # simulation time
float64 landing_time_mean_s      # simulation time
float64 landing_time_sd_s
float64 landing_latitude_deg     # mean landing point, WGS84
float64 landing_longitude_deg
float64 landing_east_m           # mean landing point in the launch frame (x east, y north)
float64 landing_north_m
float64 landing_sd_east_m
float64 landing_sd_north_m
float64 landing_correlation      # of east and north
LandingEllipse ellipse_50        # regions holding the sonde's landing with that probability,
LandingEllipse ellipse_95        # allowing for the few members they are estimated from
