//! Natural-parameter continuation (placeholder; see issue 6).
