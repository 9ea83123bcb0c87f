# Command voltages of the 15 pressure regulators (SMC ITV3050-31, 0-10 V),
# published by pneumatics on `regulator_voltages`.
#
# Same index as PmaPressures: k = 3*j + (i - 1), modules FR, FL, BL, BR, B,
# PMA i = 1..3 as in eq. (1). 0 V vents the PMA.

uint8 NUM_CHANNELS=15

std_msgs/Header header

float64[15] voltage      # analog output command [V], in [0, 10]
