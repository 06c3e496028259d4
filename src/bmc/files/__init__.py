"""Every reader and writer of the project's files (TOML and CSV). Import the module you need."""
