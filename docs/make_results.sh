#!/usr/bin/env bash
# Regenerate every table and figure of the README and docs/ from the shipped defaults and
# models (evaluation seeds 0-99; tuning seeds 10,000 and up are used only by the tuning
# scripts: benchmarks/belief_study.py tuning, benchmarks/tune_controllers.py). Run from a
# fresh install:
#     pip install torch==2.13.0 && pip install -e ".[all]" && bash docs/make_results.sh
# FAST=1 runs everything on a few episodes (a smoke test of the script, not figures to quote).
# ONLY="compare learned ..." runs those sections only (names below); the default is all of them.
# ONLY=tuning re-tunes the controllers' hand-tuned parameters and ONLY=belief_tuning compares the
# filter variants, both on seeds 10,000+ (docs/tuning.md, docs/belief_tuning.json; not part of
# the default run: their output is the shipped defaults that every other section evaluates).
# docs/results.md and every marked table of the README and docs/ are rewritten at the end from
# the JSON (benchmarks/readme_tables.py; the text around a table is not: reread it).
set -euo pipefail
cd "$(dirname "$0")/.."
export MPLBACKEND=Agg
episodes=100
filter_episodes=50
# the default filter before 2026-12-25 (the box margin 0), which the gap split and the replays
# of docs/belief.md diagnosed; their commands pin it with belief_gap.py --fields
margin0='{"rao_blackwellised_box_margin": 0.0}'
[ "${FAST:-0}" = 1 ] && episodes=10 && filter_episodes=5
all="bench compare learned bound suite filters team2 cotrain belief team sampling backends evasive rllib"
only="${ONLY:-$all}"
want() { [[ " $only " == *" $1 "* ]]; }
for name in $only; do
    [[ " $all tuning belief_tuning " == *" $name "* ]] ||
        { echo "unknown section '$name' (sections: $all tuning belief_tuning)" >&2; exit 2; }
done
if [[ " $only " == *" tuning "* ]]; then
    python benchmarks/tune_controllers.py --json docs/tuning.json --markdown docs/tuning.md
    python benchmarks/tune_circle_escape.py --json docs/circle_escape.json  # docs/team.md
    # docs/team.md, "The safety shield": its mass and horizon for the learned pair and circle
    # (every variant of docs/team.md's tuning table, for both controllers and targets; that table
    # was made before the spacing rule, so these variants turn it off)
    shield='{"off": {}, "m0.25_h1": {"controller": "CTRL+shield", "shield_spacing": 0.0, "shield_mass": 0.25, "shield_horizon": 1},
             "m0.1_h1": {"controller": "CTRL+shield", "shield_spacing": 0.0, "shield_mass": 0.1, "shield_horizon": 1},
             "m0.25_h3": {"controller": "CTRL+shield", "shield_spacing": 0.0, "shield_mass": 0.25, "shield_horizon": 3},
             "m0.1_h3": {"controller": "CTRL+shield", "shield_spacing": 0.0, "shield_mass": 0.1, "shield_horizon": 3},
             "m0.1_h5": {"controller": "CTRL+shield", "shield_spacing": 0.0, "shield_mass": 0.1, "shield_horizon": 5},
             "m0.05_h3": {"controller": "CTRL+shield", "shield_spacing": 0.0, "shield_mass": 0.05, "shield_horizon": 3}}'
    for ctrl in mappo circle; do
        for target in patrol constant_velocity; do
            python benchmarks/controller_variants.py --controller "$ctrl" --n-seekers 2 --target "$target" \
                --seeds 10000-10099 --workers 2 --chunk 10 --variants "${shield//CTRL/$ctrl}" \
                --json "benchmarks/results/shield/${ctrl}_s2_${target}_rerun.json"
            # its spacing rule, on and off (docs/team.md, "The spacing rule")
            python benchmarks/controller_variants.py --controller "$ctrl+shield" --n-seekers 2 \
                --target "$target" --seeds 10000-10099 --workers 2 --chunk 10 \
                --variants '{"spacing0": {"shield_spacing": 0.0}, "spacing5": {"shield_spacing": 5.0}}' \
                --json "benchmarks/results/shield_spacing/${ctrl}_s2_${target}.json"
        done
    done
fi
if [[ " $only " == *" belief_tuning "* ]]; then  # docs/belief.md, "Tuning"
    python benchmarks/belief_study.py tuning --seeds "$episodes" --controllers circle \
        --variants '{"bw0.2": {"regularisation_bandwidth": 0.2}, "bw0.3": {"regularisation_bandwidth": 0.3},
                     "bw0.3_ess0.5": {"regularisation_bandwidth": 0.3, "resample_ess": 0.5},
                     "bw0.6": {"regularisation_bandwidth": 0.6}, "bw0.8": {"regularisation_bandwidth": 0.8},
                     "no_floor": {"outlier_probability": 0.0}}' \
        --out docs/belief_tuning.json
    # docs/belief.md, "Replays on the tuning seeds": filters replayed on greedy's and circle's
    # flights against the 50,000-particle filter on the same readings (about 17 minutes)
    # (on the default filter before 2026-12-25, the box margin 0, which they diagnosed)
    replay() {  # NAME VARIANTS
        PYTHONPATH=$PWD python benchmarks/belief_gap.py --controllers greedy circle \
            --targets patrol constant_velocity --seeds 10000-10099 --no-flown-reference \
            --fields "$margin0" --variants "$2" --json "benchmarks/results/belief_replay/$1.json"
    }
    replay screen1 '{"ess0.5": {"resample_ess": 0.5}, "ess0.8": {"resample_ess": 0.8}, "systematic": {"resampler": "systematic"},
        "residual": {"resampler": "residual"}, "bw0.1": {"rao_blackwellised_bandwidth": 0.1},
        "bw0.3": {"rao_blackwellised_bandwidth": 0.3}, "floor0": {"outlier_probability": 0.0}}'
    replay particles '{"n3k": {"n_particles": 3000}, "n4k": {"n_particles": 4000}, "n8k": {"n_particles": 8000},
        "rb_50k": {"n_particles": 50000}, "bootstrap_2k": {"particle_filter": "bootstrap"}}'
    replay ablation_50k '{"rb_50k": {"n_particles": 50000}, "rb_50k_bw0": {"n_particles": 50000, "rao_blackwellised_bandwidth": 0.0},
        "rb_50k_floor0": {"n_particles": 50000, "outlier_probability": 0.0},
        "rb_50k_bw0_floor0": {"n_particles": 50000, "rao_blackwellised_bandwidth": 0.0, "outlier_probability": 0.0},
        "reg_50k": {"n_particles": 50000, "particle_filter": "regularised"}}'
    replay velocity_box_50k '{"boot_50k_v3": {"particle_filter": "bootstrap", "n_particles": 50000, "prior_velocity": 3.0},
        "rb_50k_v3": {"n_particles": 50000, "prior_velocity": 3.0}, "rb_50k_v1.8": {"n_particles": 50000, "prior_velocity": 1.8}}'
    replay margin '{"margin0.5": {"rao_blackwellised_box_margin": 0.5},
        "margin0.25": {"rao_blackwellised_box_margin": 0.25},
        "margin0.5_50k": {"rao_blackwellised_box_margin": 0.5, "n_particles": 50000}}'
    # two short checks (4 and 10 seeds of circle's and greedy's patrol): the moment-matching
    # prototype, and the margins 1 and 0.5
    PYTHONPATH=$PWD python benchmarks/belief_gap.py --controllers circle --targets patrol \
        --seeds 10000-10003 --chunk 2 --no-flown-reference --fields "$margin0" \
        --variants '{"hard": {"belief_class": "box_pf:HardClipParticleBelief"}, "box": {"belief_class": "box_pf:BoxParticleBelief"},
                     "box_50k": {"belief_class": "box_pf:BoxParticleBelief", "n_particles": 50000}}' \
        --json benchmarks/results/belief_replay/moment_match_4seeds.json
    PYTHONPATH=$PWD python benchmarks/belief_gap.py --controllers circle greedy --targets patrol \
        --seeds 10000-10009 --no-flown-reference --fields "$margin0" \
        --variants '{"margin1": {"rao_blackwellised_box_margin": 1.0}, "margin0.5": {"rao_blackwellised_box_margin": 0.5},
                     "margin1_50k": {"rao_blackwellised_box_margin": 1.0, "n_particles": 50000}}' \
        --json benchmarks/results/belief_replay/margin_10seeds.json
    # docs/belief.md, "The margin in the library, in closed loop": the box margin 0.5 (the
    # default since) against 0 flown on the tuning seeds (greedy about 25 minutes, circle 10)
    for ctrl in greedy circle; do
        python benchmarks/belief_study.py tuning --controllers "$ctrl" --seeds 100 --greedy-seeds 100 \
            --filters margin0_2k bootstrap_50k --variants '{"margin0.5": {"rao_blackwellised_box_margin": 0.5}}' \
            --section tuning --out "benchmarks/results/box_margin/tuning_$ctrl.json"
    done
fi

# speed first, on a quiet machine, beside the paper's own simulator (pip install pyfebol==0.5.4
# fast_histogram: pyfebol declares no dependencies, and its loop imports fast_histogram):
# the default filter and the paper's bootstrap filter interleaved, four runs of each (README "Speed")
if want bench; then
    for run in 1 2 3 4; do
        multiseek bench --repeats 3 --peer --json "benchmarks/results/bench_reg_$run.json"
        multiseek bench --repeats 3 --peer --particle-filter bootstrap \
            --json "benchmarks/results/bench_boot_$run.json"
    done
    # the load-robust least CPU time per step (the PettingZoo env; the batched core at B = 256)
    { python benchmarks/cpu_min.py single; python benchmarks/cpu_min.py batched 256; } \
        > benchmarks/results/cpu_min.jsonl
    # the first version (da30a06) and this tree interleaved (README "Speed")
    bash benchmarks/against_first_version.sh benchmarks/results/first_version
fi
# README: the seekers on the paper's scenario (CIs, localised share, paired differences vs circle)
if want compare; then
    multiseek compare --episodes "$episodes" --seed 0 --target patrol --vs circle --workers 2 \
        --json docs/compare_patrol.json --plot docs/compare_patrol.png
fi
# README and docs/results.md: the learned seekers over three training seeds at one budget
# (trains the runs missing from runs/learned_seeds first: about 40 minutes on 2 cores)
if want learned; then
    python benchmarks/learned_seeds.py train --root runs/learned_seeds --timesteps 150000 \
        --n-envs 8 --max-minutes 40
    python benchmarks/learned_seeds.py evaluate --root runs/learned_seeds --episodes "$episodes" \
        --json docs/learned_seeds.json --md docs/learned_seeds.md --png docs/learned_seeds.png
fi
# the bound that holds by construction (docs/bound_check.json)
if want bound; then
    multiseek bound-check --controllers hover,random,circle,greedy,mpc,dqn,ddpg,td3 \
        --episodes "$episodes" --seed 0 --json docs/bound_check.json
fi
# the target suite (patrol, patrol_random, constant_velocity, waypoints, zigzag, evasive)
if want suite; then
    python benchmarks/suite_table.py --episodes "$episodes" --seed 0 --workers 2 --json docs/suite.json
fi
# README: the filters on the same readings (default, bootstrap, 50k reference, EKF, UKF)
if want filters; then
    multiseek compare-filters --controller circle --episodes "$filter_episodes" --seed 0 \
        --json docs/filters.json --plot docs/filters.png
fi
# README: the two-seeker comparison with mappo, and the MPC's decision time at S = 2
if want team2; then
    multiseek compare --n-seekers 2 --controllers circle,greedy,mpc,mappo,mappo+shield --episodes "$episodes" \
        --seed 0 --vs circle --workers 2 --json docs/compare_team2.json --plot docs/compare_team2.png
    # the same with velocity actions: the learned team flies unquantised, as it was trained
    multiseek compare --n-seekers 2 --controllers circle,greedy,mpc,mappo,mappo_mixed,mappo+shield,mappo_mixed+shield \
        --episodes "$episodes" --seed 0 --vs circle --workers 2 --action-mode continuous \
        --json docs/compare_team2_continuous.json --plot docs/compare_team2_continuous.png
    python benchmarks/mpc_decision.py --n-seekers 2 --seeds 0-4 > benchmarks/results/mpc_decision_s2.json
    # multiseek/models/MAPPO.md: the shipped team against the second training seed's
    python benchmarks/controller_variants.py --controller mappo --n-seekers 2 --target patrol \
        --seeds "0-$((episodes - 1))" --workers 2 --json benchmarks/results/mappo_seeds.json \
        --variants '{"seed0_discrete": {}, "seed1_discrete": {"path": "benchmarks/results/mappo_seed1/team_iter635.pt"},
                     "seed0_continuous": {"config": {"action_mode": "continuous"}},
                     "seed1_continuous": {"path": "benchmarks/results/mappo_seed1/team_iter635.pt",
                                          "config": {"action_mode": "continuous"}}}'
    # docs/training_seeds.md: the learned pair on seeds 200-299, which no training touched, and
    # the checks of the training-seed mend (the runs before it: learned_seeds_before.json)
    multiseek compare --n-seekers 2 --controllers greedy,mappo --episodes "$episodes" --seed 200 \
        --workers 2 --no-floor --json benchmarks/results/training_seeds/team2_seeds200.json
    # docs/training_seeds.md: the pair's two training steps run again on the training seeds
    # (benchmarks/results/mappo_reseeded/), against the shipped team, on 0-99 and on 200-299
    reseeded=benchmarks/results/mappo_reseeded/team_iter732.pt
    for seeds in 0-99 200-299; do
        python benchmarks/controller_variants.py --controller mappo --n-seekers 2 --target patrol \
            --seeds "$seeds" --workers 2 --json "benchmarks/results/mappo_reseeded/eval_${seeds/-/_}.json" \
            --variants "{\"shipped_discrete\": {}, \"reseeded_discrete\": {\"path\": \"$reseeded\"},
                         \"shipped_continuous\": {\"config\": {\"action_mode\": \"continuous\"}},
                         \"reseeded_continuous\": {\"path\": \"$reseeded\", \"config\": {\"action_mode\": \"continuous\"}}}"
    done
    # (--after: the SB3 runs retrained after the training-seed mend, the box margin 0 on the AVX2
    # AMD, 2026-12-24, the study of the shipped models, kept in benchmarks/results/learned_seeds_margin0/;
    # --circle: circle's compare run of that sitting)
    python benchmarks/training_seeds.py --before benchmarks/results/training_seeds/learned_seeds_before.json \
        --after benchmarks/results/learned_seeds_margin0/learned_seeds.json \
        --circle benchmarks/results/compare_patrol_avx2.json --team docs/compare_team2.json \
        --team-heldout benchmarks/results/training_seeds/team2_seeds200.json \
        --json benchmarks/results/training_seeds/summary.json
fi
# docs/belief.md: the default filter against the bootstrap and the 50,000-particle filter
if want belief; then
    python benchmarks/belief_study.py evaluation --seeds "$episodes" --greedy-seeds "$episodes"
    # docs/belief.md, "A poor geometry": the hovering seeker, whose bearings come from one point
    python benchmarks/belief_study.py evaluation --controllers hover --targets patrol constant_velocity \
        --filters default_2k margin0_2k bootstrap_2k bootstrap_50k --reference bootstrap_50k \
        --section hover_filters --seeds "$episodes" --out benchmarks/results/hover_filters.json
    python benchmarks/belief_study.py motion --seeds 50
    # docs/belief.md, "The filter's share of the gap": the closed-loop gap to the 50,000-particle
    # filter split into the filter's share and the flight's (about 16 minutes each), on the
    # default filter before 2026-12-25 (the box margin 0, the split that diagnosed it) and on
    # the default
    PYTHONPATH=$PWD python benchmarks/belief_gap.py --controllers greedy circle \
        --targets patrol constant_velocity --seeds "0-$((episodes - 1))" \
        --fields "$margin0" --json benchmarks/results/belief_gap.json
    PYTHONPATH=$PWD python benchmarks/belief_gap.py --controllers greedy circle \
        --targets patrol constant_velocity --seeds "0-$((episodes - 1))" \
        --json benchmarks/results/belief_gap_default.json
    # docs/belief.md, "Less position noise with a few manoeuvring slots" (the table there is
    # written by hand from these JSON files' summaries)
    python benchmarks/belief_study.py motion --seeds 50 --out benchmarks/results/motion_mixtures_rb.json \
        --variants '{"pn0.35_man0.05_0.5": {"position_noise": 0.35, "motion_model": "manoeuvre", "manoeuvre_fraction": 0.05, "manoeuvre_velocity_noise": 0.5},
         "pn0.5_man0.05_0.5": {"position_noise": 0.5, "motion_model": "manoeuvre", "manoeuvre_fraction": 0.05, "manoeuvre_velocity_noise": 0.5},
         "pn0.35_man0.1_0.5": {"position_noise": 0.35, "motion_model": "manoeuvre", "manoeuvre_fraction": 0.1, "manoeuvre_velocity_noise": 0.5},
         "pn0.35_man0.05_1.0": {"position_noise": 0.35, "motion_model": "manoeuvre", "manoeuvre_fraction": 0.05, "manoeuvre_velocity_noise": 1.0},
         "pn0.35_man0.2_0.5": {"position_noise": 0.35, "motion_model": "manoeuvre", "manoeuvre_fraction": 0.2, "manoeuvre_velocity_noise": 0.5}}'
    python benchmarks/belief_study.py motion --seeds 100 --out benchmarks/results/motion_mixtures_rb_100.json \
        --variants '{"pn0.35_man0.05_0.5": {"position_noise": 0.35, "motion_model": "manoeuvre", "manoeuvre_fraction": 0.05, "manoeuvre_velocity_noise": 0.5}}'
fi
# docs/team.md and README: teams of 1-4 seekers (about an hour on 2 cores at 100 seeds;
# TEAM_SEEDS=0-19 runs the first 20)
if want team; then
    python benchmarks/team_table.py --controllers circle,greedy,mpc,mappo,mappo_mixed,circle+shield,mappo+shield \
        --targets patrol,constant_velocity --seekers 1,2,3,4 --seeds "${TEAM_SEEDS:-0-$((episodes - 1))}" \
        --workers 2 --json docs/team.json --png docs/team.png
    # teams of two and three with velocity actions (docs/team.md, "Velocity actions")
    python benchmarks/team_table.py --controllers circle,greedy,mpc,mappo,mappo_mixed,circle+shield,mappo+shield,mappo_mixed+shield \
        --targets patrol,constant_velocity --seekers 2,3 --seeds "${TEAM_SEEDS:-0-$((episodes - 1))}" \
        --workers 2 --action-mode continuous --json docs/team_continuous.json \
        --png docs/team_continuous.png
    # docs/team.md, "What the belief allows a team": seekers held around the true target (an
    # oracle) against the linear limit of the belief's motion model (1 minute)
    python benchmarks/team_limit.py --seeds "0-$((episodes - 1))" --json benchmarks/results/team_limit.json
fi
# the TorchRL face's sampling throughput with a MAPPO-size policy in the loop
if want sampling; then
    python benchmarks/torchrl_sampling.py --num-envs 256 --steps 100 --repeats 3 \
        > benchmarks/results/torchrl_sampling.json
fi
# docs/team.md, "Co-training": the co-trained pair of benchmarks/results/cotrain/ (iteration 800
# of a 30-minute train-team --co-train-target run) against the patrol and its own target
if want cotrain; then
    python benchmarks/cotrain_eval.py --team benchmarks/results/cotrain/pair_iter800.pt \
        --seeds "0-$((episodes - 1))" --workers 2 --json benchmarks/results/cotrain_eval.json
fi
# README "Backends": the batched core on the numpy and torch backends, the same 256 worlds
if want backends; then
    python examples/torch_backend.py --batch 256 --steps 100 | tee benchmarks/results/torch_backend.txt
fi
# docs/evasive.md: two alternating rounds (the orbit re-tuned on seeds 10,000+, the target
# retrained; about 25 minutes) and the manoeuvre-aware belief against the evasive target
if want evasive; then
    # multiseek/models/EVASIVE.md: the three training seeds of the evasive target (the shipped
    # one is seed 1, chosen on the tuning seeds 10,000-10,099), 2 minutes
    python benchmarks/evasive_seeds.py --models seed0=benchmarks/results/evasive_seeds/seed0/evasive_target.zip \
        seed1=multiseek/models/evasive_target.zip seed2=benchmarks/results/evasive_seeds/seed2/evasive_target.zip \
        --json benchmarks/results/evasive_seeds/summary.json
    mkdir -p runs/evasive_r2
    multiseek train-target --seeker circle --init multiseek/models/evasive_target.zip --rounds 2 \
        --respond tune --timesteps 30000 --episodes "$episodes" --out runs/evasive_r2/target.zip \
        --no-progress
    cp runs/evasive_r2/target.rounds.json docs/evasive_rounds.json  # the full report, with CIs
    python benchmarks/belief_study.py evaluation --controllers circle --targets patrol zigzag evasive \
        --filters default_2k --variants '{"manoeuvre": {"motion_model": "manoeuvre"}}' \
        --reference default_2k --section evasive_manoeuvre --seeds "$episodes"
    # the strips of docs/evasive.md: seed 0, circle against the evasive and the patrol target
    for target in evasive patrol; do
        strip=docs/evasive_strip.png
        [ "$target" = patrol ] && strip=docs/evasive_patrol_strip.png
        multiseek render --controller circle --target "$target" --seed 0 --out "$strip"
    done | tee benchmarks/results/evasive_strips.txt
fi
# docs/rllib.md: the shipped RLlib pair against the scripted and SB3 seekers (torch only)
if want rllib; then
    python benchmarks/rllib/eval_pair.py shipped "$filter_episodes" docs/rllib_eval_pair.json
fi
python benchmarks/readme_tables.py results docs/results.md
# every table marked "<!-- table: KIND SOURCE -->" in the README, docs/ and the models' cards,
# from its JSON
python benchmarks/readme_tables.py fill
