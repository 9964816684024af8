output:
  force_rate: 200000
