"""Co-simulation of a system of FMUs: system files, inputs, wiring, the master, its recorder,
the letter's experiment."""
