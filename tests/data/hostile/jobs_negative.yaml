# --jobs -1.
# args: sweep {file} --vary physics.max_torque=50,100 --out {out} --jobs -1
# exit: 2
# expect: argument --jobs: found -1, expected an integer >= 0
name: jobs
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
