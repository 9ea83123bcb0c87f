# Volumetric air flow at the shared supply inlet of the regulator manifold,
# published by pneumatics on `supply/flow` (SMC PFM711 flow sensor on the
# real robot, the supply model in simulation).
#
# The flow is stated at standard reference conditions ANR (ISO 8778):
# 20 degC, 101.3 kPa absolute, 65 % relative humidity, which is what the
# sensor's L/min ANR reading means. 1 L/min = 1/60000 m^3/s.

float64 REFERENCE_TEMPERATURE_K=293.15
float64 REFERENCE_PRESSURE_PA=101300.0

std_msgs/Header header

float64 flow             # volumetric flow [m^3/s] at ANR reference conditions, >= 0
float64 variance         # variance of flow [(m^3/s)^2]; 0 = unknown
