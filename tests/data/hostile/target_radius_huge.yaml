# A target radius of 10^300 m (check accepted it; the plot then hung drawing the disc).
# args: run {file} --engine kinematic --no-record --quiet --out {out}
# exit: 2
# expect: robots[0].target_radius: found 1e+300 m, expected at most the workspace's smaller side, 20 m
name: huge-target
workspace: [30, 20]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0, target_radius: 1.0e300}
