"""Plants: the arms bmc learns on and tests against. A plant never imports the composition code."""
