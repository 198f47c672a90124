"""TrafficFluid vehicle nodes: BeaconFrame in, AccelCommand out."""
