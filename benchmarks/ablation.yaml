# The ablation (issue 15): the lab's pipeline against the full one, open loop against
# closed, for the lab and optimal designs, 20 seeds each at the default step; plus the
# closed loop under the scenario's `lab` disturbance preset.
#   drake-bridge campaign --matrix benchmarks/ablation.yaml --workers 2 \
#       --out benchmarks/results/ablation
trials: 20
first_seed: 0
designs: [lab, optimal]
pipelines: [lab+lab, robust+full]
loops: [open, closed]
extra:
  - {design: lab, pipeline: robust+full, loop: closed, disturbances: lab}
  - {design: optimal, pipeline: robust+full, loop: closed, disturbances: lab}
