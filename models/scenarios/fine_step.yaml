# The default scenario judged by a finer physics step: 2 ms instead of 3 ms.
# At 3 ms the corner-sphere contact chatters enough to topple a bridge built on a ~2 mm
# balance margin (the `optimal` design) that stands at 2 ms; the build runs ~1.2-1.6x
# slower. Use it to judge tight designs:
#   drake-bridge build --scenario models/scenarios/fine_step.yaml --design optimal
physics:
  plant: {time_step: 0.002}
