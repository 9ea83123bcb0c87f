# Pneumatic energy spent since the last reset, published by energy_monitor on
# `energy`. E = integral of P_in * Vdot dt, eq. (26) of the paper.

string CONVENTION_GAUGE="gauge"        # gauge supply pressure x flow at ANR (the paper's, eq. 26)
string CONVENTION_ABSOLUTE="absolute"  # absolute supply pressure x flow at ANR
string CONVENTION_EXERGY="exergy"      # isothermal exergy p_a * Q_a * ln(p / p_a)

std_msgs/Header header

string convention        # one of the CONVENTION_* values
float64 energy           # energy since reset [J]
float64 power            # current pneumatic power [W]
float64 distance         # planar distance travelled since reset [m], from odometry
float64 cost_of_transport  # E / (m g d) [-]; 0 while distance is 0
float64 elapsed          # time integrated since reset [s]
float64 mass             # robot mass m used for the cost of transport [kg]
uint32 gaps              # number of sample gaps longer than the gap threshold
uint32 out_of_order      # number of samples dropped for a stamp older than the last
