# The smallest float as a time step: the ratio to the control period overflows.
# args: check {file}
# exit: 2
# expect: limits.physics_steps
name: denormal
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
simulation: {duration: 4}
physics: {timestep: 5.0e-324}
