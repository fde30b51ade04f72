# A small study: the paper's decoupled scenario, three trigger strategies x two seeds, 5 s each.
#   .venv/bin/hexa-fleet sweep missions/sweeps/paper_seeds_strategies.yaml --out runs/sweep-paper
name: paper-seeds-strategies
scenario: ../scenarios/paper_scenario_noise.yaml
duration_s: 5
axes:
  seed: [1, 2]
  strategy: [fixed, switching, relative]
