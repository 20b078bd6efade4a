"""The co-simulation engine: FMU archives and model descriptions (archives), the FMI value types
(values), one FMU instance of any FMI version (fmi), the system as plain data (system) and its
readers and writer (ssp, osp), the connections as index plans (wiring), the master's loop (master)
with its compiled Jacobi step (batch), and the results files (results). It knows FMI and SSP/OSP
only, nothing of vehicles or controllers: the CLI and the scenario glue (orchestration.run.cosimulate)
import it."""
