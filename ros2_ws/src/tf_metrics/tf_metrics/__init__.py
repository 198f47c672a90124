"""TrafficFluid metrics node: density, flow and speed from WorldState."""
