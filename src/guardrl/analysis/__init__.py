"""Tables in, tables out: pandas only (no torch, no gymnasium)."""
