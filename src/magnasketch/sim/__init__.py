"""The virtual Crazyflie: plant, sensors, board and ink."""
