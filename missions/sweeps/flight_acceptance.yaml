# The flight acceptance set as a sweep (docs/flight_tuning.md): the cascade on the rigid hexa_2kg,
# the paper's envelope, wind and noise, 10 seeds x 30 s, relative trigger. With the paper's
# position laws as params axes its rows reproduce docs/flight_study.json's acceptance runs
# (tests/fleet/test_sweep.py checks two seeds figure for figure).
#   .venv/bin/hexa-fleet sweep missions/sweeps/flight_acceptance.yaml --out runs/flight-acceptance
name: flight-acceptance
scenario: ../scenarios/flight_helix.yaml
duration_s: 30
axes:
  seed: [1, 2, 3, 4, 5, 6, 7, 8, 9, 10]
  strategy: [relative]
