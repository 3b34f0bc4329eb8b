# Test registrations: see docs/CONVENTIONS.md
