tool:
  tcp_mm: [0, 0, 1e300]
