particles:
  source: list
  list: [[0.3, 0.2, 0.01, 0, 0, 0], [0.3, 0.2, 0.01, 0, 0, 0]]
