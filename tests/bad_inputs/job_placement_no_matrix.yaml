robot:
  placement: placement_no_matrix.yaml
