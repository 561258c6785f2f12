#!/usr/bin/env bash
# colcon build of the workspace in the project's environment (see scripts/env.sh).
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
colcon build --event-handlers console_cohesion- summary+ "$@"
