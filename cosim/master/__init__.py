"""The co-simulation master: runs FMI 2.0 and FMI 3.0 co-simulation FMUs, mixed, at a fixed communication step.

It knows FMUs, not cars (libcosim's vocabulary): a :class:`~cosim.master.simulator.Simulator` is one FMU
instance (its FMI 2.0 and 3.0 adapters are :mod:`cosim.master.fmi2_simulator` and
:mod:`cosim.master.fmi3_simulator`), a :class:`~cosim.master.system.System` the components and their
connections, an *algorithm* (:mod:`cosim.master.algorithm`) decides who steps when and moves values along
connections, an *execution* (:mod:`cosim.master.execution`) owns time, and *observers*
(:mod:`cosim.master.observers`) record.  :mod:`cosim.master.results` writes and reads the recorded results;
:mod:`cosim.master.ssp` loads and writes SSP 1.0 archives.  Nothing here imports ``plant``, ``controllers``,
``fmus`` or the car study.
"""
