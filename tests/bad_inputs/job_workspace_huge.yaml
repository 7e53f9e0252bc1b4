safety:
  workspace: [-1e300, -1, -1, 1, 1, 1]
