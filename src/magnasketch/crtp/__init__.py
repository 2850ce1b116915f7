"""A virtual Crazyflie over the real protocol: CRTP over UDP, one datagram per packet."""
