segment:
  "h\nmm": 80
