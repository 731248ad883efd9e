# design --design longest's top-counterweights profile (friction 0, +-2 mm at 95 %: 325.6 mm)
name: top_counterweights
placements:
  - {level: 1, y_mm: 125.276}
  - {level: 1, y_mm: -125.276}
  - {level: 2, y_mm: 117.470}
  - {level: 2, y_mm: -117.470}
  - {level: 3, y_mm: 102.588}
  - {level: 3, y_mm: -102.588}
  - {level: 4, y_mm: 68.262}
  - {level: 4, y_mm: -68.262}
  - {level: 5, y_mm: 102.456}
  - {level: 5, y_mm: -102.456}
  - {level: 5, y_mm: 0.000}
