#!/usr/bin/env bash
# Regenerate the sample bags in bags/ with the current build (deterministic lockstep runs:
# same tree, same messages), each a chunk-compressed MCAP (zstd chunks with CRCs):
#   force  bags/force_feedback_lockstep (the force_feedback run of `make demo`) and
#          bags/index.json;
#   crane  bags/crane_excitation_0p2hz and bags/crane_excitation_0p1hz (the paper's open-loop
#          identification experiments on the default crane_joint plant, reduced to the two
#          topics identification needs) and bags/crane_index.json.
# Usage: scripts/make_sample_bags.sh [force] [crane]   (default: both)
# CRANE_WORK_DIR=dir keeps the full crane runs (figures, logs) there.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID_OVERRIDE:-$(( ($$ % 90) + 5 ))}
scenarios=install/hydraulic_scenarios/lib/hydraulic_scenarios
parts=("$@")
[[ ${#parts[@]} -gt 0 ]] || parts=(force crane)
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT

make_force() {
    "$scenarios/force_scenario" --out "$work/force" --strategy force_feedback \
        --no-static-check --no-progress
    rm -rf bags/force_feedback_lockstep
    # The recorder's bag as it is (already chunk-compressed; the counts are in metadata.yaml).
    cp -r "$work/force/force_feedback/bag" bags/force_feedback_lockstep
    rm -f bags/force_feedback_lockstep/recorder_counts.json
    python - "$work/force/metrics.json" <<'PY'
import json, sys
from pathlib import Path
metrics = json.load(open(sys.argv[1]))['force_feedback']['metrics']
metrics.pop('wall_time_s', None)
Path('bags/index.json').write_text(json.dumps({'force_feedback_lockstep': metrics},
                                              indent=2) + '\n')
PY
    echo "wrote bags/force_feedback_lockstep and bags/index.json"
}

make_crane() {
    local crane_work=${CRANE_WORK_DIR:-$work/crane}
    "$scenarios/crane_scenario" table1 --out "$crane_work" --no-progress
    python - "$crane_work" <<'PY'
import json, shutil, sys
from pathlib import Path
from hydraulic_identification.core.crane_bag import load_crane_experiment
from hydraulic_recording.bag import compact_bag
from hydraulic_identification.core.minimal_model import identify_minimal_model
work = Path(sys.argv[1])
index = {}
for frequency, name in ((0.2, 'crane_excitation_0p2hz'), (0.1, 'crane_excitation_0p1hz')):
    target = Path('bags') / name
    if target.exists():
        shutil.rmtree(target)
    compact_bag(work / f'{frequency:g}hz' / 'bag', target,
                ['/crane_joint_measurement', '/valve_command'])
    run = json.loads((work / f'{frequency:g}hz' / 'metrics.json').read_text())['run']
    fit = identify_minimal_model(load_crane_experiment(target)).as_dict()
    for key in ('compute_time_s', 'source'):
        fit.pop(key)
    index[name] = {'run': run, 'fit': fit}
Path('bags/crane_index.json').write_text(json.dumps(index, indent=2) + '\n')
PY
    echo "wrote bags/crane_excitation_0p2hz, bags/crane_excitation_0p1hz and bags/crane_index.json"
}

for part in "${parts[@]}"; do
    case $part in
        force) make_force ;;
        crane) make_crane ;;
        *) echo "usage: $0 [force] [crane]" >&2; exit 2 ;;
    esac
done
