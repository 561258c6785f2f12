#!/usr/bin/env bash
# make demo: the force-feedback experiment of Conrad & Jensen through the ROS graph, in lockstep.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID_OVERRIDE:-$(( ($$ % 90) + 5 ))}
exec "$(dirname "$0")/../install/hydraulic_scenarios/lib/hydraulic_scenarios/force_scenario" \
    --out out/demo "$@"
