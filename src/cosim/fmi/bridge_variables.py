"""UgvSerialBridge.fmu's variables: a robot over a serial link or TCP in place of Ugv.fmu.

The variables of Ugv.fmu (cosim.fmi.ugv_variables), plus the parameters ``port`` (a serial device path, or
``socket://HOST:PORT`` for a robot on TCP, as pyserial's URLs), ``baud`` [bit/s] and ``reply_timeout`` [s],
and two outputs on the link: ``link.round_trip`` [s] of the last exchange and ``link.frames_dropped``, the
invalid frames received so far. The bridge itself is C (fmus/native/c/bridge.c, over firmware/core's
protocol code); what it computes about the robot is cosim.ugv.bridge_functions.
"""

from __future__ import annotations

from ..parameters import POSITIVE, Bounds
from ..wire import MAX_BAUD
from .ugv_variables import ugv_variables
from .variables import Variable


def bridge_variables() -> list[Variable]:
    """Every variable of UgvSerialBridge.fmu (the names are a contract): Ugv.fmu's, then the link's."""
    return ugv_variables() + [
        Variable("port", "parameter", "serial device path, or socket://HOST:PORT for a robot on TCP", None, "",
                 "String"),
        Variable("baud", "parameter", "serial baud rate (ignored by pseudo-terminals and TCP)", None, 115200,
                 "Integer", bounds=Bounds(1, MAX_BAUD)),
        Variable("reply_timeout", "parameter", "longest wait for the robot's feedback in a step", "s", 0.1,
                 bounds=POSITIVE),
        Variable("link.round_trip", "output", "time from sending the last command to its feedback", "s"),
        Variable("link.frames_dropped", "output", "invalid frames received from the robot so far", None,
                 type="Integer"),
    ]
