# Cupp-E default map: an institute floor, 150 x 80 m, 10 px per metre (ROS map_server format).
image: institute.pgm
resolution: 0.1
origin: [0.0, 0.0, 0.0]
negate: 0
# p = (255 - value) / 255; free when p < free_thresh: values 250..255 are floor, as in the assignment.
occupied_thresh: 0.65
free_thresh: 0.02
mode: trinary
cuppe:
  cup_value: 150
  station_value: 100
  elevator_values: [128, 132]
  start: 0
