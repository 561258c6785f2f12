"""ROS-free cores: bag I/O, response metrics, identification (numpy/scipy/rosbags only)."""

from hydraulic_identification.core.bag_io import (BagError, BagSink, TopicCount, read_bag,
                                                   read_messages, register_type, salvage_bag)
from hydraulic_identification.core.response_metrics import (SinusoidFit, StepMetrics,
                                                             fit_sinusoid, step_metrics)

__all__ = ['BagError', 'BagSink', 'TopicCount', 'read_bag', 'read_messages', 'register_type',
           'salvage_bag', 'SinusoidFit', 'StepMetrics', 'fit_sinusoid', 'step_metrics']
