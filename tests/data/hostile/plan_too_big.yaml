# A product of axes of 10^6 variants: refused before planning (it planned for tens of minutes).
# args: sweep {file} --vary physics.max_torque=lin:1:100:1000 --vary lbcs.gains.robots=lin:0.1:1:1000 --out {out} --jobs 1 --quiet
# exit: 2
# expect: --vary and --seeds: found 1000000 variants (1000 x 1000 x 1 seeds), expected at most 20000 (limits.variants
name: vary
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
