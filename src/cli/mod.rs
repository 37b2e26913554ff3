//! The command-line interface: `hemobim check`, `hemobim mesh` and the global flags.
