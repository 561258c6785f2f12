"""The QoS ``ros2 bag play`` offers: the profile rosbag2's player adapts from a topic's
recorded offers (``offered_qos_profiles``), and ``--qos-profile-overrides-path``'s profiles.
Pure: rclpy is imported only to build a profile (:meth:`QosSpec.to_rclpy`).
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ['QosOverrideError', 'QosSpec', 'DEFAULT_QOS', 'DEFAULT_DEPTH', 'HISTORY',
           'RELIABILITY', 'DURABILITY', 'LIVELINESS', 'INFINITE_NS',
           'adapt_offer_to_recorded_offers', 'qos_overrides_from_yaml', 'qos_spec_from_recorded']

NS_PER_S = 1_000_000_000
#: rmw_qos_profile_default.depth: the history rosbag2's player offers (``default_history``).
DEFAULT_DEPTH = 10


class QosOverrideError(ValueError):
    """A ``--qos-profile-overrides-path`` document rosbag2 would refuse; the text is its."""


INFINITE_NS = 2 ** 63 - 1        # rmw's infinite duration (9223372036 s 854775807 ns)

#: rmw policy values (rclpy's and rosbags' enums use the same numbers)
HISTORY = {'system_default': 0, 'keep_last': 1, 'keep_all': 2}
RELIABILITY = {'system_default': 0, 'reliable': 1, 'best_effort': 2}
DURABILITY = {'system_default': 0, 'transient_local': 1, 'volatile': 2}
LIVELINESS = {'system_default': 0, 'automatic': 1, 'manual_by_topic': 3}
_POLICIES = {'history': HISTORY, 'reliability': RELIABILITY, 'durability': DURABILITY,
             'liveliness': LIVELINESS}
_DURATIONS = ('deadline', 'lifespan', 'liveliness_lease_duration')


@dataclass(frozen=True)
class QosSpec:
    """A publisher's QoS in rmw's terms (durations in ns, 0 = the default)."""

    history: int = HISTORY['keep_last']
    depth: int = DEFAULT_DEPTH
    reliability: int = RELIABILITY['reliable']
    durability: int = DURABILITY['volatile']
    deadline_ns: int = 0
    lifespan_ns: int = 0
    liveliness: int = LIVELINESS['system_default']
    liveliness_lease_duration_ns: int = 0
    avoid_ros_namespace_conventions: bool = False

    def compatibility(self) -> tuple:
        """What rosbag2 compares between offers (not history, depth or lifespan)."""
        return (self.reliability, self.durability, self.deadline_ns, self.liveliness,
                self.liveliness_lease_duration_ns)

    def to_rclpy(self):
        from rclpy.duration import Duration
        from rclpy.qos import (DurabilityPolicy, HistoryPolicy, LivelinessPolicy, QoSProfile,
                               ReliabilityPolicy)

        return QoSProfile(
            history=HistoryPolicy(self.history), depth=self.depth,
            reliability=ReliabilityPolicy(self.reliability),
            durability=DurabilityPolicy(self.durability),
            deadline=Duration(nanoseconds=self.deadline_ns),
            lifespan=Duration(nanoseconds=self.lifespan_ns),
            liveliness=LivelinessPolicy(self.liveliness),
            liveliness_lease_duration=Duration(nanoseconds=self.liveliness_lease_duration_ns),
            avoid_ros_namespace_conventions=self.avoid_ros_namespace_conventions)


#: ``Rosbag2QoS{}``: rmw_qos_profile_default (keep last 10, reliable, volatile).
DEFAULT_QOS = QosSpec()


def _time_ns(value) -> int:
    return min(INFINITE_NS, int(value.sec) * NS_PER_S + int(value.nsec))


def qos_spec_from_recorded(qos) -> QosSpec:
    """A recorded offer (a ``rosbags.interfaces.Qos``) as a :class:`QosSpec`."""
    def number(policy) -> int:
        return int(getattr(policy, 'value', policy))      # rosbags' enums are not IntEnums

    return QosSpec(number(qos.history), int(qos.depth), number(qos.reliability),
                   number(qos.durability), _time_ns(qos.deadline), _time_ns(qos.lifespan),
                   number(qos.liveliness), _time_ns(qos.liveliness_lease_duration),
                   bool(qos.avoid_ros_namespace_conventions))


def adapt_offer_to_recorded_offers(topic: str, offers: list[QosSpec]
                                   ) -> tuple[QosSpec, str | None]:
    """rosbag2's ``Rosbag2QoS::adapt_offer_to_recorded_offers``: the profile to offer and the
    warning to log (None: none). No offers: the default; all offers alike in what decides
    compatibility: the first with the default history (keep last 10); else the default."""
    if not offers:
        return DEFAULT_QOS, None
    if all(o.compatibility() == offers[0].compatibility() for o in offers[1:]):
        first = offers[0]
        return QosSpec(HISTORY['keep_last'], DEFAULT_DEPTH, *(
            getattr(first, name) for name in (
                'reliability', 'durability', 'deadline_ns', 'lifespan_ns', 'liveliness',
                'liveliness_lease_duration_ns', 'avoid_ros_namespace_conventions'))), None
    return DEFAULT_QOS, (
        f'Not all original publishers on topic {topic} offered the same QoS profiles. '
        'Rosbag2 cannot yet choose an adapted profile to offer for this mixed case. '
        'Falling back to the rosbag2_storage default publisher offer.')


def _duration_ns(key: str, value) -> int:
    if not value:
        return 0
    if not isinstance(value, dict) or 'sec' not in value or 'nsec' not in value:
        raise QosOverrideError('Time overrides must include both seconds (sec) and nanoseconds '
                               '(nsec).')
    total = int(value['sec']) * NS_PER_S + int(value['nsec'])
    if total < 0:
        raise QosOverrideError('Time duration may not be a negative value.')
    return min(INFINITE_NS, total)


def qos_overrides_from_yaml(document) -> dict[str, QosSpec]:
    """rosbag2's ``convert_yaml_to_qos_profile``: ``{topic: {policy: value}}`` as parsed from
    the YAML file -> the profile of each topic (rclpy's ``QoSProfile(**policies)``: what is
    not given is rmw's default; history or depth must be given)."""
    if document is None:
        return {}
    if not isinstance(document, dict):
        raise QosOverrideError('QoS profile overrides must map topic names to QoS profiles.')
    profiles = {}
    for topic, policies in document.items():
        if not isinstance(policies, dict):
            raise QosOverrideError(f'QoS profile of topic {topic} must be a mapping of policies.')
        values = {}
        for key, value in policies.items():
            if key in _DURATIONS:
                values[key + '_ns'] = _duration_ns(key, value)
            elif key in _POLICIES:
                names = _POLICIES[key]
                if str(value).lower() not in names:
                    raise QosOverrideError(f'Unknown {key} policy `{value}` for QoS profile '
                                           f'(one of {", ".join(names)}).')
                values[key] = names[str(value).lower()]
            elif key in ('depth', 'avoid_ros_namespace_conventions'):
                if not isinstance(value, (int, bool)) or value < 0:
                    raise QosOverrideError(f'`{key}` may not be a negative value.')
                values[key] = int(value) if key == 'depth' else bool(value)
            else:
                raise QosOverrideError(f'Unexpected key `{key}` for QoS profile.')
        if 'history' not in values and 'depth' not in values:
            raise QosOverrideError('History and/or depth settings are required.')
        if values.get('history', HISTORY['keep_last']) == HISTORY['keep_last'] \
                and 'depth' not in values:
            raise QosOverrideError('History set to KEEP_LAST without a depth setting.')
        profiles[str(topic)] = QosSpec(**values)
    return profiles
