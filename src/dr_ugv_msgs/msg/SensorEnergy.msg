# The position sensor's count and energy so far, at one fast period (dr_ugv_sim.gate).
std_msgs/Header header    # stamp: t_k
uint32 samples            # samples delivered
uint32 lost               # samples the sensor made that were lost on the way
uint32 triggered          # measurements made: samples + lost
float64 energy            # J: idle power over the time so far plus the energy of each measurement
