output:
  urscript_laser_out: 8
