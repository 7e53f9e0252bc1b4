plan:
  normal_k: 40000
