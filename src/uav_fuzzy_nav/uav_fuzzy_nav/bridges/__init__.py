"""Bridges to autopilots: frame and unit conversions between an autopilot's own interface and
our nodes' (pure: numbers in, numbers out; the nodes convert the messages)."""
