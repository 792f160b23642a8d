"""The simulator's flow, for analyses built on it (periodic orbits, continuation).

One place for what they use of the simulator's internals: the DAE of a model
(:class:`System`, :func:`get_system`), the closed-form flow of the affine modes and its
derivatives (:class:`ExactPropagator`, :func:`mode_flow`, :func:`saltation`,
:func:`flow_jacobian`), the hybrid driver with its modes, trace and IDAS propagator
(:class:`HybridRun`, :class:`Mode`, :class:`Trace`, :class:`IdasPropagator`), the
non-affine slip mode (:class:`VelocitySlip`), the cubic Hermite interpolation of the
samples (``hermite``), SUNDIALS' messages held during a call
(:func:`held_solver_messages`) and the option rules (:func:`check_options`). It is a
developer API: it may change between releases without deprecation.
"""

# re-exported for the analyses built on the simulator ("import X as X" marks a re-export)
from . import _hermite
from ._dae import System as System
from ._dae import VelocitySlip as VelocitySlip
from ._dae import _held_solver_messages
from ._dae import get_system as get_system
from ._exact import ExactPropagator as ExactPropagator
from ._exact import flow_jacobian as flow_jacobian
from ._exact import mode_flow as mode_flow
from ._exact import saltation as saltation
from ._hybrid import HybridRun as HybridRun
from ._hybrid import IdasPropagator as IdasPropagator
from ._hybrid import Mode as Mode
from ._hybrid import Trace as Trace
from ._options import check_options as check_options

#: the cubic Hermite interpolation of samples (values and rates), and SUNDIALS' messages held during a call
hermite, held_solver_messages = _hermite, _held_solver_messages

__all__: list[str] = []  # a developer API, not documented as the package's public one
