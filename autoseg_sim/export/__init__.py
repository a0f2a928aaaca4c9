"""Robot programs from a run: what the robots did (``program``), made small enough for a controller
(``decimate``), and written in a vendor's format by a post-processor (``postprocessor``; one module
per format under ``formats``).  ``autoseg-sim export-program`` is the command line."""
