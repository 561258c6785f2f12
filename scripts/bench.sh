#!/usr/bin/env bash
# make bench: real-time performance against baselines in one run (not part of make test).
# Settings (environment): BENCH_DURATION_S (60), BENCH_REPEATS (3), BENCH_BASELINE_DURATION_S
# (20), BENCH_REALTIME_PRIORITY (0 = normal scheduling), BENCH_PIN_CPUS (1: plant and
# controller on CPUs of their own), BENCH_WATCHDOG_TRIALS (5);
# options are passed on to `python -m bench` (--help lists them).
set -euo pipefail
cd "$(dirname "$0")/.."
# shellcheck disable=SC1091
source scripts/env.sh
# A domain of this run's own (like scripts/test.sh), DDS on loopback.
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID_OVERRIDE:-$(( ($$ % 90) + 5 ))}
export PYTHONPATH="$PWD${PYTHONPATH:+:$PYTHONPATH}"
echo "${BENCH_MODULE:-bench}: ROS_DOMAIN_ID=$ROS_DOMAIN_ID, load $(cut -d' ' -f1-3 /proc/loadavg)"
# BENCH_MODULE: another entry point of the bench (scripts/soak.sh: bench.soak).
exec python -m "${BENCH_MODULE:-bench}" "$@"
