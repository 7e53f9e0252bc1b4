output:
  laser_signal: "do\x1bLaser"
