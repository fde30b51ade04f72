"""The fleet bus: event-triggered neighbour states over Zenoh (session, wire message, inbox)."""
