preprocess:
  sor_k: 2.5
