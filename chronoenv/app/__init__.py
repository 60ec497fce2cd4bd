"""The application: the `chronoenv` command line (`cli`, the one table of commands), and the
jobs it runs: `compare`, `reproduce`, `train_command` and `demo`."""
