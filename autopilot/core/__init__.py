"""Pure controller core: stdlib, numpy and the contracts (mission model, config errors). No
sockets, clocks, logging or zenoh."""
