"""Pure controller core: stdlib + numpy + scipy only. No sockets, clocks, logging or zenoh."""
