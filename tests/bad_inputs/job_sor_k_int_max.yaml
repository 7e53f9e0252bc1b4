preprocess:
  sor_k: 2147483647
