//! Channel flow models (issue 4). Placeholder.
