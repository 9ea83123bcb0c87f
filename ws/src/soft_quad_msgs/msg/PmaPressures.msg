# Target pressures of the 15 pneumatic muscle actuators (PMAs), gauge [Pa],
# published by pneumatics on `pma_pressures`.
#
# Module-major: index k = 3*j + (i - 1), with module j in the order
# FR, FL, BL, BR, B (j = 0..4, see LimbCurves) and PMA i = 1..3 of that
# module as in eq. (1) of the paper (PMA 1 on the module's +X axis, PMAs 2
# and 3 at +120 and +240 degrees).

uint8 NUM_PMAS=15
uint8 PMAS_PER_MODULE=3

std_msgs/Header header

float64[15] pressure     # gauge pressure [Pa], index 3*j + (i - 1)
