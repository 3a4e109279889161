# Ground truth of one frame's measurement window, for scoring acceleration-limit flaggers.
# Magnitudes from the flight's equations of motion sampled at the accelerometer rate:
# specific force |a - g| (what an accelerometer reads) and kinematic |a|, m/s^2.
# header.stamp: the frame's stamp (as on telemetry); the window is the second before it.
std_msgs/Header header
uint32 frame_number                 # RS41 frame counter, as on telemetry
float64 window_start_s              # simulation time
float64 window_end_s
uint32 samples                      # acceleration samples in the window
float64 specific_force_limit_mps2
float64 specific_force_peak_mps2
float64 specific_force_peak_time_s  # simulation time of the peak sample
bool specific_force_exceeded        # peak above the limit
float64 specific_force_time_above_s # time above the limit within the window
float64 kinematic_limit_mps2
float64 kinematic_peak_mps2
float64 kinematic_peak_time_s
bool kinematic_exceeded
float64 kinematic_time_above_s
