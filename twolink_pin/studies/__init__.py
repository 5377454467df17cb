"""Studies: the paper's scenario and tables, scenario files, comparisons and sweeps."""
