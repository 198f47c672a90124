"""TrafficFluid world node: steps the ring road, publishes BeaconFrame, WorldState."""
