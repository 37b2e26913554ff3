//! The TOML scene schema, its validation with errors that name the field, and physical units.
