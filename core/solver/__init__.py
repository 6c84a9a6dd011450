"""The rig solver (thesis chapter 4, Algorithms 1-4)."""
