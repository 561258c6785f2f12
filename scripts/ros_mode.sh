#!/usr/bin/env bash
# Print "system" when a ROS 2 Jazzy install outside this repository is sourced, else "wheels".
repo="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
if [[ "${ROS_DISTRO:-}" == "jazzy" ]]; then
    IFS=: read -r -a prefixes <<< "${AMENT_PREFIX_PATH:-}"
    for prefix in "${prefixes[@]}"; do
        if [[ -n "$prefix" && "$prefix" != "$repo"/* && -f "$prefix/share/rclpy/package.xml" ]]; then
            echo system
            exit 0
        fi
    done
fi
echo wheels
