# A vertical wind profile, e.g. one sounding of a weather model interpolated to its levels.
# The simulation interpolates linearly between levels and holds the end values beyond them.
# Valid when: all arrays have the same length (w_mps may be empty, meaning zero everywhere),
# at least one level, every value finite, altitudes strictly increasing, and every speed
# within the bounds below. The twin also enforces: at most 2048 levels, altitudes within
# [-1000, 100000] m, gust_intensity_mps at most 15 m/s, at most 69632 bytes of CDR.
float64 MAX_HORIZONTAL_SPEED_MPS = 150.0
float64 MAX_VERTICAL_SPEED_MPS = 30.0
std_msgs/Header header
float64[] altitude_m            # geometric altitude above mean sea level, strictly increasing
float64[] u_mps                 # towards east
float64[] v_mps                 # towards north
float64[] w_mps                 # upwards; empty = zero at every level
float64 gust_intensity_mps      # RMS gust speed; negative or NaN = keep the current gusts
