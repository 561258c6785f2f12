# Source this file (bash, zsh): DDS of every ROS process started from this shell on loopback
# UDP only, without Fast DDS's shared-memory transport (loopback_udp.xml beside this file says
# why). scripts/env.sh sources it; on a ROS 2 install source it after install/setup.bash:
#   source install/hydraulic_common/share/hydraulic_common/dds/loopback.sh
if [ -n "${BASH_SOURCE:-}" ]; then _hyd_dds="${BASH_SOURCE[0]}"; else _hyd_dds="${(%):-%x}"; fi
_hyd_dds="$(cd "$(dirname "$_hyd_dds")" && pwd)/loopback_udp.xml"
if [ -f "$_hyd_dds" ]; then
    export FASTRTPS_DEFAULT_PROFILES_FILE="$_hyd_dds"
    # SYSTEM_DEFAULT: rmw_fastrtps then takes the participant from the profile as it is.
    export ROS_AUTOMATIC_DISCOVERY_RANGE=SYSTEM_DEFAULT
else
    # Never SYSTEM_DEFAULT without the profile: that would be multicast on every interface.
    echo "loopback.sh: $_hyd_dds is missing; falling back to ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST" >&2
    unset FASTRTPS_DEFAULT_PROFILES_FILE
    export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
fi
unset _hyd_dds
