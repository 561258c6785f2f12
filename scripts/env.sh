# Source this file (bash): the project's environment for building, running and testing.
# Every process that makes a ROS node must keep DDS on loopback: this file makes it so.
# The setup files ROS generates reference unset variables: source them without `set -u`.
case $- in *u*) _had_nounset=1; set +u;; *) _had_nounset=0;; esac
_here="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
# DDS on loopback UDP only, no shared memory (FASTRTPS_DEFAULT_PROFILES_FILE +
# ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT; the profile says why).
# shellcheck disable=SC1091
source "$_here/hydraulic_common/hydraulic_common/dds/loopback.sh"
export ROS_DOMAIN_ID=${ROS_DOMAIN_ID:-42}
if [[ -f "$_here/.venv/bin/activate" ]]; then
    # shellcheck disable=SC1091
    source "$_here/.venv/bin/activate"
fi
if [[ "$("$_here/scripts/ros_mode.sh")" == wheels && -n "${VIRTUAL_ENV:-}" && ":${AMENT_PREFIX_PATH:-}:" != *":$VIRTUAL_ENV:"* ]]; then
    # ROS from the PyPI wheels: the venv is the ROS prefix.
    export CMAKE_PREFIX_PATH="$VIRTUAL_ENV${CMAKE_PREFIX_PATH:+:$CMAKE_PREFIX_PATH}"
    export AMENT_PREFIX_PATH="$VIRTUAL_ENV${AMENT_PREFIX_PATH:+:$AMENT_PREFIX_PATH}"
fi
if [[ -f "$_here/install/setup.bash" ]]; then
    # shellcheck disable=SC1091
    source "$_here/install/setup.bash"
fi
if [[ $_had_nounset == 1 ]]; then set -u; fi
unset _here _had_nounset
