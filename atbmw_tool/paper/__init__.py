"""The paper's tables regenerated, and the ``--check`` gate that fails when they drift.

``gates`` holds the Gate/Table types and tolerances; one module per stage builds its tables
(``design_tables``, ``pid_tables``, ``simulation_tables``, ``identification_tables``) and
``check`` runs the stages and reads back their gates.
"""

from .check import STAGES, check_existing, run_paper
from .gates import GAIN_ABS_TOL, KD_REL_TOL, Gate, PaperResult, Table, default_config_dir, default_data_dir

__all__ = ["STAGES", "check_existing", "run_paper", "GAIN_ABS_TOL", "KD_REL_TOL", "Gate",
           "PaperResult", "Table", "default_config_dir", "default_data_dir"]
