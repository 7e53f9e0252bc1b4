robot:
  placement: no_such_placement.yaml
