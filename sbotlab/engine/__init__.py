"""Layer 3: the simulator, a pure function of (params, state, key): the world, sensors, CTRNN, fitness,
start orientations, batched evaluation, the robot-test protocol and the N-robot world."""
