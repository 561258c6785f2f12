"""plant_sim parameters the process tests share."""

from __future__ import annotations

__all__ = ['EVERY_SAMPLE']

# For realtime runs whose every sample is checked (recordings without a gap): catch up however
# far behind a loaded test machine leaves the plant. plant_sim's default (realtime_max_lag_s
# 0.25 s) drops the samples due longer ago than that, so that its watchdog never runs late.
EVERY_SAMPLE = {'mode': 'realtime', 'realtime_max_lag_s': 10.0}
