"""ros2topic's ``--qos-*`` options and the profile they give (``topic echo``, ``topic pub``).
rclpy is imported when they are used, not with the module.
"""

import argparse

__all__ = ['add_qos_arguments', 'qos_profile_from_arguments']


def add_qos_arguments(parser: argparse.ArgumentParser, subscribe_or_publish: str,
                      default_profile: str) -> None:
    """ros2topic's ``--qos-*`` options (choices and help texts as in Jazzy)."""
    from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSLivelinessPolicy,
                           QoSPresetProfiles, QoSReliabilityPolicy)

    parser.add_argument(
        '--qos-profile', choices=QoSPresetProfiles.short_keys(), default=default_profile,
        help=f'Quality of service preset profile to {subscribe_or_publish} with (default: '
             f'{default_profile})')
    default_history = QoSPresetProfiles.get_from_short_key(default_profile).history.short_key
    parser.add_argument(
        '--qos-depth', metavar='N', type=int,
        help=f'Queue size setting to {subscribe_or_publish} with (overrides depth value of '
             '--qos-profile option)')
    parser.add_argument(
        '--qos-history', choices=QoSHistoryPolicy.short_keys(),
        help=f'History of samples setting to {subscribe_or_publish} with (overrides history '
             f'value of --qos-profile option, default: {default_history})')
    for policy, name, what in ((QoSReliabilityPolicy, 'reliability', 'reliability'),
                               (QoSDurabilityPolicy, 'durability', 'durability')):
        parser.add_argument(
            f'--qos-{name}', choices=policy.short_keys(),
            help=f'Quality of service {what} setting to {subscribe_or_publish} with (overrides '
                 f'{what} value of --qos-profile option, default: Compatible profile with '
                 'running endpoints )')
    parser.add_argument(
        '--qos-liveliness', choices=QoSLivelinessPolicy.short_keys(),
        help=f'Quality of service liveliness setting to {subscribe_or_publish} with (overrides '
             'liveliness value of --qos-profile option')
    parser.add_argument(
        '--qos-liveliness-lease-duration-seconds', type=float,
        help=f'Quality of service liveliness lease duration setting to {subscribe_or_publish} '
             'with (overrides liveliness lease duration value of --qos-profile option')


def qos_profile_from_arguments(args: argparse.Namespace):
    """The preset ``--qos-profile`` with the ``--qos-*`` overrides, as ros2topic's
    ``profile_configure_short_keys``: a transient-local profile gets depth 1 if it had 0."""
    import copy

    from rclpy.duration import Duration
    from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSLivelinessPolicy,
                           QoSPresetProfiles, QoSReliabilityPolicy)

    profile = copy.copy(QoSPresetProfiles.get_from_short_key(args.qos_profile))
    if args.qos_history:
        profile.history = QoSHistoryPolicy.get_from_short_key(args.qos_history)
    if args.qos_durability:
        profile.durability = QoSDurabilityPolicy.get_from_short_key(args.qos_durability)
    if args.qos_reliability:
        profile.reliability = QoSReliabilityPolicy.get_from_short_key(args.qos_reliability)
    if args.qos_liveliness:
        profile.liveliness = QoSLivelinessPolicy.get_from_short_key(args.qos_liveliness)
    lease_s = args.qos_liveliness_lease_duration_seconds
    if lease_s and lease_s >= 0:
        profile.liveliness_lease_duration = Duration(seconds=lease_s)
    if args.qos_depth and args.qos_depth >= 0:
        profile.depth = args.qos_depth
    elif profile.durability == QoSDurabilityPolicy.TRANSIENT_LOCAL and profile.depth == 0:
        profile.depth = 1
    return profile
