#!/bin/sh
# Rebuilds the demo world and its models, resumably: every stage skips when its output exists,
# and the training stages resume from their checkpoints (build/world/*/ckpt.pt) when interrupted.
#   sh world/build_demo.sh            # everything, seed 8, ~40 min on 2 shared cores
#   WORK=/tmp/w STEPS_MDM=50 ... sh world/build_demo.sh   # a quick smoke run
set -eu
cd "$(dirname "$0")/.."
PY=${PY:-/usr/bin/python3}
WORK=${WORK:-build/world}
SEED=${SEED:-8}
N_TRAIN=${N_TRAIN:-6000}
N_TEST=${N_TEST:-400}
STEPS_TEXT=${STEPS_TEXT:-1000}
# The shipped MDM: 1600 steps (cosine schedule for 1600), resumed to 2000 (schedule for 2000),
# then resumed to 6000 (schedule for 6000: a warm restart at lr 4.6e-4).
STEPS_MDM=${STEPS_MDM:-"1600 2000 6000"}
# Demo world v2 (issue 15): the v1 MDM, as its f16 release holds it, continued for STEPS_MDM2 steps
# (a fresh AdamW, warm-up and cosine decay from 3e-4) with MDM's velocity and foot-contact losses.
STEPS_MDM2=${STEPS_MDM2:-3000}
# The evaluator: 4000 steps with 4000 extra composites of training pairs (v1: 2000 steps, none).
STEPS_EVAL=${STEPS_EVAL:-4000}
EVAL_COMPOSITES=${EVAL_COMPOSITES:-4000}
TYPE=${TYPE:-f16}
DEMO=${DEMO:-models/demo.mact}
EVAL=${EVAL:-models/eval.mact}
mkdir -p "$WORK"
stage() { echo "== $1 ($(date +%H:%M:%S))"; }

stage "dataset"
[ -f "$WORK/test.npz" ] || "$PY" world/dataset.py --out "$WORK" --seed "$SEED" --n-train "$N_TRAIN" --n-test "$N_TEST"

stage "text encoder (masked LM)"
[ -f "$WORK/text/distilbert/pytorch_model.bin" ] || \
    "$PY" world/train_text.py --data "$WORK" --out "$WORK/text" --steps "$STEPS_TEXT" --seed "$SEED"

stage "evaluator (in the background) and MDM"
EVAL_PID=""
if [ ! -f "$WORK/eval/t2m/text_mot_match/model/finest.tar" ]; then
    "$PY" world/train_eval.py --data "$WORK" --out "$WORK/eval" --steps "$STEPS_EVAL" --seed "$SEED" \
        --composites "$EVAL_COMPOSITES" > "$WORK/eval.log" 2>&1 &
    EVAL_PID=$!
fi
for S in $STEPS_MDM; do LAST=$S; done
DONE=$("$PY" -c "import json,sys; print(json.load(open(sys.argv[1]))['steps'])" "$WORK/mdm/log.json" 2>/dev/null || echo 0)
if [ ! -f "$WORK/mdm/model.pt" ] || [ "$DONE" != "$LAST" ]; then
    for S in $STEPS_MDM; do
        [ "$DONE" -ge "$S" ] 2>/dev/null && continue
        "$PY" world/train_mdm.py --data "$WORK" --text "$WORK/text/distilbert" --out "$WORK/mdm" \
            --steps "$S" --seed "$SEED"
        DONE=$S
    done
fi
if [ ! -f "$WORK/mdm2/model.pt" ]; then
    [ -f "$WORK/demo_v1.mact" ] || "$PY" weights_converter/convert.py mdm --mdm "$WORK/mdm/model.pt" \
        --bert "$WORK/text/distilbert" --mean "$WORK/Mean.npy" --std "$WORK/Std.npy" --type "$TYPE" \
        --name multiact-world-demo -o "$WORK/demo_v1.mact"
    "$PY" world/train_mdm.py --data "$WORK" --text "$WORK/text/distilbert" --out "$WORK/mdm2" --init "$WORK/demo_v1.mact" \
        --steps "$STEPS_MDM2" --lr 3e-4 --lambda-vel 1.0 --lambda-foot 0.5 --seed "$SEED"
fi
if [ -n "$EVAL_PID" ]; then
    wait "$EVAL_PID" || { echo "evaluator training failed, see $WORK/eval.log"; exit 1; }
    tail -n 1 "$WORK/eval.log"
fi

stage "export through weights_converter/convert.py"
if [ ! -f "$DEMO" ] || [ ! -f "$EVAL" ] || [ "$WORK/mdm2/model.pt" -nt "$DEMO" ] || \
   [ "$WORK/eval/t2m/text_mot_match/model/finest.tar" -nt "$EVAL" ]; then
    "$PY" world/export.py --work "$WORK" --mdm "$WORK/mdm2" --type "$TYPE" --demo "$DEMO" --eval "$EVAL"
fi

stage "ParamGate: φ's step rule and size for this model, then the calibration (multiact calibrate)"
# The paper's raw step η ∇L with η = 0.02 was set for its 512-wide MDM; on this model the gradient
# is ~1e-5 of x_t, so that step changes nothing. A quick probe on the calibration prompts (one layer,
# one t̂, two candidate tokens) scores each (rule, η) by the "fixed best θ" dual MM-dist: the raw
# rule at the η v1's probe chose (0.02 … 2000 probed then, models/eta_probe.txt of v1) and the
# normalised rule x ← x − η‖x‖∇L/‖∇L‖ (docs/method.md) at two fractions of ‖x_t‖. The full
# calibration then runs at the best (models/paramgate.mact) and at the paper's φ
# (models/paramgate_paper_phi.mact). The benchmark's held-out prompts play no part in this choice.
PROBES=${PROBES:-"raw:20 normalized:0.001 normalized:0.002 normalized:0.005"}
CAL="--model $DEMO --evaluator $EVAL --prompts models/calib_prompts.txt --seeds 2 --frames 120"
if [ ! -f "$WORK/calib/paramgate.mact" ] || [ "$DEMO" -nt "$WORK/calib/paramgate.mact" ] || \
   [ "$EVAL" -nt "$WORK/calib/paramgate.mact" ]; then
    make -s cli
    BEST=""
    BEST_ERR=""
    : > "$WORK/eta_probe.txt"
    for P in $PROBES; do
        R=${P%%:*}
        E=${P#*:}
        rm -rf "$WORK/eta_probe_${R}_$E"
        build/multiact calibrate $CAL --out "$WORK/eta_probe_${R}_$E" --candidates 2 --layers 5 --steps 46 \
            --eta "$E" --step-rule "$R" > "$WORK/eta_probe_${R}_$E.log"
        ERR=$(awk '/fixed best θ/ {print $4}' "$WORK/eta_probe_${R}_$E.log")
        BB=$(awk '/^  backbone/ {print $2}' "$WORK/eta_probe_${R}_$E.log")
        echo "$R η $E: fixed θ $ERR (backbone $BB)" | tee -a "$WORK/eta_probe.txt"
        if [ -z "$BEST" ] || awk -v a="$ERR" -v b="$BEST_ERR" 'BEGIN { exit !(a < b) }'; then
            BEST=$P
            BEST_ERR=$ERR
        fi
    done
    BR=${BEST%%:*}
    BE=${BEST#*:}
    echo "chosen: step rule $BR, η = $BE" | tee -a "$WORK/eta_probe.txt"
    rm -rf "$WORK/calib_best" "$WORK/calib_paper"
    build/multiact calibrate $CAL --out "$WORK/calib_best" --candidates 3 --eta "$BE" --step-rule "$BR" \
        > "$WORK/calib_best.log"
    build/multiact calibrate $CAL --out "$WORK/calib_paper" --candidates 3 --eta 0.02 > "$WORK/calib_paper.log"
    cp "$WORK/calib_paper/paramgate.mact" models/paramgate_paper_phi.mact
    cp "$WORK/calib_paper.log" models/calib_report_paper_phi.txt
    cp "$WORK/eta_probe.txt" models/eta_probe.txt
    rm -rf "$WORK/calib"
    cp -r "$WORK/calib_best" "$WORK/calib"
    cp "$WORK/calib/paramgate.mact" models/paramgate.mact
    (echo "φ: η = $BE, step rule $BR (probe: models/eta_probe.txt), r = 18"; cat "$WORK/calib_best.log") \
        > models/calib_report.txt
fi

stage "tests"
"$PY" world/test_world.py
stage "done"
