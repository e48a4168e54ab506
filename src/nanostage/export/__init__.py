"""C99 code generation of the controller side of the loop (``nanostage export-c``).

:func:`generate_c` writes the PID, the friction compensator and the DAC of the compiled
loop as ``nanostage_controller.h`` and ``nanostage_controller.c``: no dynamic memory, no
global state, ``<math.h>`` only, from the same packed parameters the loop runs on. Each
compensator kind has its own emitter (``_registry.EMITTERS``: none, every Kalman R law,
DOB, ESO, the LuGre/GMS model feedforward); docs/export.md gives the API, the scaling and
the verification.
"""

from ._generate import HEADER_NAME, SOURCE_NAME, generate_c
from ._precision import PRECISIONS
from ._registry import supported_compensators

__all__ = ["HEADER_NAME", "PRECISIONS", "SOURCE_NAME", "generate_c", "supported_compensators"]
