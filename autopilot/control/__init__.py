"""The paper's control laws as a pure core (Cao et al. 2021): stdlib, numpy, numba and the
contracts. No sockets, clocks, logging or zenoh."""
