"""Command-line interface; every subcommand is a thin wrapper over a public function."""
