"""Native (Python-free) controller FMUs: the run-time laws generated as C from their design artifacts.

A pythonfmu FMU needs the host to provide a Python interpreter (its binary calls into libpython); a controller
is a discrete-time linear system plus a small static allocation, so it can be plain C — the same code that
would run on an ECU.  :mod:`fmus.native.codegen` writes the law (``law.h``, ``law.c``),
:mod:`fmus.native.package` adds the fixed FMI 2.0 glue (``templates/fmi2_glue.c``), compiles and zips;
with ``fmi_version=3`` it makes the FMI 3.0 twin instead (:mod:`fmus.native.fmi3`: the same FMI 2.0 sources
wrapped by ``templates/fmi3_glue.c``, a translated modelDescription).

The plant is native too: :mod:`fmus.native.plant_package` packages the hand-written C of the vehicle, road and
manoeuvre (``plant_c/``) as ``Vehicle.fmu`` and ``Road.fmu``; :mod:`fmus.native.plant_lib` runs the same C in
process through ctypes.

Build: ``python -m fmus.native --out build/native [--fmi-version 2|3|both]`` (or ``python -m fmus.build --native``,
``cosim build --native``).
"""
from __future__ import annotations

from .codegen import controllers, generate_law
from .package import (
    DEFAULT_OUT,
    DEFAULT_OUT3,
    build_native_all,
    build_native_fmu,
    default_out,
    is_up_to_date,
    native_paths,
)
from .plant_package import build_native_plant, build_road_fmu, build_vehicle_fmu

__all__ = ["controllers", "generate_law", "build_native_fmu", "build_native_all", "native_paths",
           "is_up_to_date", "default_out", "DEFAULT_OUT", "DEFAULT_OUT3", "build_native_plant", "build_vehicle_fmu",
           "build_road_fmu"]
