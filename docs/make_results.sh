#!/usr/bin/env bash
# Regenerate every table and figure of the README and docs/ from the shipped defaults and
# models (evaluation seeds 0-99; tuning seeds 10,000 and up are used only by the tuning
# sections, run with `benchmarks/belief_study.py tuning`). Run from a fresh install:
#     pip install torch==2.13.0 && pip install -e ".[all]" && bash docs/make_results.sh
# Slow parts take an argument: FAST=1 runs everything on 10 episodes (a smoke test of the
# script, not figures to quote).
set -euo pipefail
cd "$(dirname "$0")/.."
export MPLBACKEND=Agg
episodes=100
filter_episodes=50
[ "${FAST:-0}" = 1 ] && episodes=10 && filter_episodes=5

# README: the seekers on the paper's scenario (CIs, localised share, paired differences vs circle)
multiseek compare --episodes "$episodes" --seed 0 --target patrol --vs circle --workers 2 \
    --json docs/compare_patrol.json --plot docs/compare_patrol.png
# README: the filters on the same readings (default, bootstrap, 50k reference, EKF, UKF)
multiseek compare-filters --controller circle --episodes "$filter_episodes" --seed 0 \
    --json docs/filters.json --plot docs/filters.png
# docs/belief.md: the default filter against the bootstrap and the 50,000-particle filter
python benchmarks/belief_study.py evaluation --seeds "$episodes" --greedy-seeds "$episodes"
python benchmarks/belief_study.py motion --seeds 50
# docs/team.md and README: teams of 1-3 seekers, and the two-seeker comparison with mappo
python benchmarks/team_table.py --controllers circle,greedy,mpc,mappo \
    --targets patrol,constant_velocity --seekers 1,2,3 --seeds "0-$((episodes - 1))" --workers 2 \
    --json docs/team.json --png docs/team.png
multiseek compare --n-seekers 2 --controllers circle,greedy,mpc,mappo --episodes "$episodes" \
    --seed 0 --vs circle --workers 2 --json docs/compare_team2.json --plot docs/compare_team2.png
python benchmarks/mpc_decision.py --n-seekers 2 --seeds 0-4
# the bound that holds by construction (docs/bound_check.json)
multiseek bound-check --controllers hover,random,circle,greedy,mpc,td3 --episodes "$episodes" \
    --seed 0 --json docs/bound_check.json
# the target suite (patrol, patrol_random, constant_velocity, waypoints, zigzag, evasive)
python benchmarks/suite_table.py --episodes "$episodes" --seed 0 --workers 2 --json docs/suite.json
# speed: on a quiet machine, beside the paper's own simulator (pip install pyfebol==0.5.4)
multiseek bench --repeats 5 --peer --json benchmarks/results/bench.json
python benchmarks/torchrl_sampling.py --num-envs 256 --steps 100 --repeats 3 \
    > benchmarks/results/torchrl_sampling.json
