particles:
  source: list
  list: [[0.3, 0.2, 0.01, 1e300, 0, 0]]
