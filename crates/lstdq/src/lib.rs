//! Least-squares critics. Filled in by the foundation issue.
