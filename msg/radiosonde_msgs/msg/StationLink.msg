# The radio link from the sonde to one ground station (link.stations), for one frame or one
# state sample: geometry, free-space budget and, for frames, what the station's receiver made
# of the frame.
uint8 RECEPTION_NONE = 0          # a state sample: no frame at this instant
uint8 RECEPTION_NOT_IN_VIEW = 1   # below the radio horizon: nothing heard
uint8 RECEPTION_CLEAN = 2         # heard without a byte error
uint8 RECEPTION_REPAIRED = 3      # heard with byte errors that Reed-Solomon repaired
uint8 RECEPTION_LOST = 4          # heard, but too damaged to decode
string station                    # the station's name
float64 distance_m                # straight line, antenna to sonde
float64 elevation_deg             # above the station's horizontal plane
float64 horizon_m                 # radio horizon for the two heights (4/3 Earth)
bool in_view                      # above the radio horizon
float64 path_loss_db              # free-space path loss
float64 received_power_dbm
float64 noise_dbm                 # in the receiver bandwidth
float64 snr_db                    # -inf when not in view
uint8 reception                   # one of the RECEPTION_ constants
uint32 byte_errors                # on-air bytes received wrong (frames only)
