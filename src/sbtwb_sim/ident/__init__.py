"""System identification of the user's bicycle from a logged run (``sbtwb identify``).

- :mod:`.logfile`: the log format (CSV or Parquet), its reader with one-line errors, its writer;
- :mod:`.simlog`: the simulator's own log of a run, through the sensor models;
- :mod:`.model`: the identification model (parameters, windows, MuJoCo rollouts);
- :mod:`.fit`: the fit on ``mujoco.sysid`` and what the log determines;
- :mod:`.report`: the report (figures, table, Rerun recording).
"""
