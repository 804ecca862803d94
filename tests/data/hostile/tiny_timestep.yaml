# A MuJoCo time step of 100 ns: 4 x 10^7 physics steps.
# args: check {file}
# exit: 2
# expect: physics.timestep: found 1e-07 s
# expect: expected at most 1000000 (limits.physics_steps
name: tiny-timestep
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4}
physics: {timestep: 1.0e-7}
