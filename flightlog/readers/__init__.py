"""Readers: one per recording format, each returning signals in SI on their own time stamps."""
