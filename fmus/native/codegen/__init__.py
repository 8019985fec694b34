"""C code of a controller's run-time law, generated from its design artifact and the vehicle parameters.

For each controller of the catalogue (passive, lqr-ca, hinf-ca, lpv-hinf, skyhook, groundhook, add, sh-add)
:func:`generate_law` writes ``law.h`` (the variable layout, the state struct, the API the FMI glue calls) and
``law.c`` (the matrices as named ``static const double`` arrays, one function per stage of the law).  Everything
that depends only on the artifact and the default vehicle parameters is computed here, in Python, by building
the project's own run-time law object (``controllers.*``) and reading its numbers, so the C constants are the
very doubles the Python law uses (written with ``repr``, which round-trips exactly).  What depends on the four
limit parameters (``damper_c_min``, ``damper_c_max``, ``arb_torque_max``, ``arb_lever``) stays a run-time value:
``LawLimits`` (c_min, c_max, c^0 = (c_min + c_max)/2 (5.5), F_max = torque / lever) is filled by the glue at
``fmi2ExitInitializationMode`` from the FMU parameters, exactly as the pythonfmu FMU rebuilds its law there.

Numerics: the scalar code (allocation, baselines, actuator models) is written in the operation order of the
Python code and compiled with ``-ffp-contract=off`` (no fused multiply-add), so it is bit-identical to Python.
Matrix-vector products sum each row in index order (``y_i = (..((0 + m_i0 x_0) + m_i1 x_1)..)``); numpy hands
them to BLAS, whose order and FMA use may differ in the last bits: that difference is what the equivalence test
measures.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Iterable

from controllers.catalogue import CONTROLLERS, SAMPLE_TIME_S, baselines
from plant.params import VehicleParams

from .c_text import SOURCE_PREAMBLE, c_array, law_header, num
from .mimo import hinf_law, lpv_law, lqr_law
from .simple import baseline_law, passive_law


@dataclass(frozen=True)
class GeneratedLaw:
    """The generated C of one controller.

    Attributes
    ----------
    controller
        CLI name.
    model_identifier
        FMU model identifier (prefix of the law's exported symbols).
    header, source
        Text of ``law.h`` and ``law.c``.
    booleans
        Boolean parameters after the Real variables: (name, start, description).
    sample_time
        The design sample time [s] the law must run at; 0 for a static law (any communication step).
    """

    controller: str
    model_identifier: str
    header: str
    source: str
    booleans: tuple[tuple[str, bool, str], ...] = ()
    sample_time: float = 0.0



def generate_law(controller: str, params: VehicleParams, artifact=None, *, origin: str = "") -> GeneratedLaw:
    """Generate ``law.h`` and ``law.c`` of one controller.

    Parameters
    ----------
    controller
        CLI name (a key of :data:`controllers.catalogue.CONTROLLERS` with a generator in :data:`GENERATORS`).
    params
        Vehicle parameters (defaults of the limit parameters, constants of the baselines and actuator models).
    artifact
        The design artifact (designed controllers only).
    origin
        What the code was generated from (for the file comments), e.g. the artifact's file name.

    Returns
    -------
    GeneratedLaw
        The header still holds the placeholder ``{guid}`` (filled by the packager once the sources are final).
    """
    if controller not in GENERATORS:
        raise KeyError(f"no native generator for controller '{controller}'")
    entry = CONTROLLERS[controller]
    ident = entry.model_identifier
    booleans = tuple((o.name, o.default, o.description) for o in entry.fmu_options)
    if entry.kind == "designed":
        if artifact is None:
            raise ValueError(f"{controller} needs its design artifact")
        fields, source = GENERATORS[controller](artifact, params)
    elif entry.kind == "baseline":
        fields, source = baseline_law(controller, params)
    else:
        fields, source = GENERATORS[controller](params)
    origin = origin or ("the vehicle parameters" if artifact is None else f"the {controller} design artifact")
    summary = entry.description
    sample_time = 0.0 if not entry.sampled else (
        float(artifact.info["sample_time"]) if artifact is not None else SAMPLE_TIME_S)
    header = law_header(ident, summary, origin, fields, params, booleans, sample_time)
    source = SOURCE_PREAMBLE.format(model_identifier=ident, summary=summary, origin=origin) + source
    return GeneratedLaw(controller, ident, header, source, booleans, sample_time)


#: the C generator of each controller's law (the baselines share :func:`baseline_law` and differ in their
#: :data:`simple._DAMPING_RULES`)
GENERATORS: dict[str, object] = {"passive": passive_law, "lqr-ca": lqr_law, "hinf-ca": hinf_law, "lpv-hinf": lpv_law,
                                 **{name: baseline_law for name in baselines()}}


def controllers() -> Iterable[str]:
    """Every controller with a native generator, in catalogue order."""
    return tuple(n for n in CONTROLLERS if n in GENERATORS)


__all__ = ["GeneratedLaw", "generate_law", "controllers", "GENERATORS", "num", "c_array"]
