"""What the identifier's services share: the failure policy of a request and parameter values.

A bad bag or request must never take the node down: it is answered with ``success`` false and
a message, and logged.
"""

from __future__ import annotations

from typing import Callable, TypeVar

from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue

from hydraulic_recording.bag import BagError
from hydraulic_identification.core.fit_quality import IdentificationError

__all__ = ['attempt', 'double_parameter']

T = TypeVar('T')


def attempt(logger, response, what: str, bag_path: str, compute: Callable[[], T]) -> T | None:
    """``compute()``; None if it failed, with ``response.success`` false, ``response.message``
    set and the failure logged: a :class:`BagError` or :class:`IdentificationError` (a bad bag
    or request) by its own message as a warning, anything else as an error naming the bag."""
    try:
        return compute()
    except (BagError, IdentificationError) as error:
        response.success = False
        response.message = str(error)
        logger.warn(f'{what} failed: {error}')
    except Exception as error:  # noqa: BLE001 - a bad bag must never take the node down
        response.success = False
        response.message = (f'{bag_path}: {what} failed unexpectedly: '
                            f'{type(error).__name__}: {error}')
        logger.error(response.message)
    return None


def double_parameter(name: str, value: float) -> Parameter:
    """A double parameter for ``set_parameters_atomically``."""
    return Parameter(name=name, value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=float(value)))
