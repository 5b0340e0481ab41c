"""The benchmark: sweeps of task x method x seed with the fast training path, vectorised evaluation,
and tables/plots in the paper's format. Tasks and methods are configured apart (configs/*.json), so N
tasks and M methods cost N + M lines of config."""
