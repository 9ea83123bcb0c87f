# Ground contact of the four limb tips (heels), published by sim on
# `foot_contacts`. Order FR, FL, BL, BR (LimbCurves.MODULE_FR..MODULE_BR).

std_msgs/Header header

bool[4] in_contact       # true while any disc of limb j touches the ground
float64[4] normal_force  # summed ground normal force on limb j [N]
