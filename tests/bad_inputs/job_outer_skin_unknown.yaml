preprocess:
  outer_skin: maybe
