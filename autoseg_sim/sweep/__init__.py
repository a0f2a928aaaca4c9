"""Parameter sweeps: many ordinary runs over bodies, planners and configuration values, on Dask.

``spec`` reads a sweep file into cases, ``case_run`` runs one case into its own folder and turns its
score into a table row, ``engine`` runs the cases on a Dask cluster (a local one by default), and
``results`` writes the table and its pictures.  ``autoseg-sim sweep`` is the command line.
"""
