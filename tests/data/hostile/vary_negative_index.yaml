# robots[-1] in --vary (it named the last robot).
# args: sweep {file} --vary robots[-1].speed=0.5,1 --out {out} --jobs 1 --quiet
# exit: 2
# expect: --vary robots[-1].speed=0.5,1: found no such key
name: vary
workspace: [30, 30]
robots:
  - {start: [5, 5], target: [20, 12], speed: 1.0}
