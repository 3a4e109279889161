# What the simulated RS41 transmits in one frame (1 Hz of simulation time).
# header.stamp: simulation time of the frame; header.frame_id: the sonde's serial.
std_msgs/Header header
uint32 frame_number                  # RS41 frame counter
string serial                        # sonde serial, e.g. "S1234567"
builtin_interfaces/Time gps_time     # GPS receiver time of the fix, as UTC since the Unix epoch
float64 latitude_deg                 # WGS84
float64 longitude_deg                # WGS84
float64 altitude_m                   # above the WGS84 ellipsoid
float64 velocity_east_mps
float64 velocity_north_mps
float64 velocity_up_mps
float64 pressure_hpa
float64 temperature_c
float64 humidity_percent             # relative humidity, 0..100
float64 battery_v
uint8 satellites                     # satellites used in the fix
float64 frame_peak_acceleration_mps2 # largest radio acceleration magnitude during the frame
bool acceleration_limit_exceeded     # the frame's acceleration-limit flag
StationLink[] link                   # each ground station's link and reception of this frame
