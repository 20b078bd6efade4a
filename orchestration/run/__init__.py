"""The life cycle of a run, owned here once: its options and their validation, the output folder
(locking, staging, atomic writes: folder), the front ends that run a scenario in one process
(simulate) or through the FMI master (cosimulate). The engine it drives is orchestration.cosim."""
