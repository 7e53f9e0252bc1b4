segment:
  layering: focused
