"""One module per robot-program format (see ``export.postprocessor``)."""
