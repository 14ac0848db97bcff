"""Verification cases: the model against closed forms and published values (docs/VERIFICATION.md)."""
