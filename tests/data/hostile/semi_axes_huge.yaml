# A thin obstacle 10^300 m long, clear of the robots (check accepted it; MuJoCo then
# refused the model, after the kinematic run, naming physics).
# args: check {file}
# exit: 2
# expect: obstacles[0].semi_axes: found [1e+300, 0.5], expected each at most the workspace's diagonal, 42.426 m
name: huge-obstacle
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
obstacles:
  - {center: [15, 25], semi_axes: [1.0e300, 0.5]}
