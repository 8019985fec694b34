"""Native (Python-free) controller FMUs: the run-time laws generated as C from their design artifacts.

A pythonfmu FMU needs the host to provide a Python interpreter (its binary calls into libpython); a controller
is a discrete-time linear system plus a small static allocation, so it can be plain C — the same code that
would run on an ECU.  :mod:`fmus.native.codegen` writes the law (``law.h``, ``law.c``),
:mod:`fmus.native.package` adds the fixed FMI 2.0 glue (``templates/fmi2_glue.c``), compiles and zips.

The plant is native too: :mod:`fmus.native.plant_package` packages the hand-written C of the vehicle, road and
manoeuvre (``plant_c/``) as ``Vehicle.fmu`` and ``Road.fmu``; :mod:`fmus.native.plant_lib` runs the same C in
process through ctypes.

Build: ``python -m fmus.native --out build/native`` (or ``python -m fmus.build --native``, ``cosim build
--native``).
"""
from __future__ import annotations

from .codegen import controllers, generate_law
from .package import DEFAULT_OUT, build_native_all, build_native_fmu, is_up_to_date, native_paths
from .plant_package import build_native_plant, build_road_fmu, build_vehicle_fmu

__all__ = ["controllers", "generate_law", "build_native_fmu", "build_native_all", "native_paths",
           "is_up_to_date", "DEFAULT_OUT", "build_native_plant", "build_vehicle_fmu", "build_road_fmu"]
