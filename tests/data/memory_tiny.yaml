# One robot for one second on the kinematic and MuJoCo engines (tests/test_memory.py).
name: memory-tiny
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [12, 8], speed: 1.0}
simulation: {duration: 1.0, engines: [kinematic, mujoco]}
