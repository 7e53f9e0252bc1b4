output:
  plan_json: pretty
