# A lin: count of 10^9 (8 GB of values before the first variant).
# args: sweep {file} --vary physics.max_torque=lin:1:100:1000000000 --out {out} --jobs 1 --quiet
# exit: 2
# expect: count: found 1000000000, expected at most 20000 (limits.variants
name: vary
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
