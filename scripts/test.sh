#!/usr/bin/env bash
# Run the test tiers (default: all of tests/) with a ROS domain of this run's own.
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
# A domain per run (0..101 is the safe range with Fast DDS): parallel or leftover processes of
# another run cannot cross-talk. Tests that start processes derive further ids from it.
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID_OVERRIDE:-$(( ($$ % 90) + 5 ))}
echo "test: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=$ROS_AUTOMATIC_DISCOVERY_RANGE," \
     "FASTRTPS_DEFAULT_PROFILES_FILE=${FASTRTPS_DEFAULT_PROFILES_FILE:-}"
if [[ $# -eq 0 ]]; then
    echo "test: ruff check (style and unused names)"
    ruff check --quiet hydraulic_* stewart_observer tests scripts bench tools
fi
python -m pytest "${@:-tests}"
