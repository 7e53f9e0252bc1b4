robot:
  placement: placement_not_rigid.yaml
