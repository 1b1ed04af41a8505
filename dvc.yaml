stages:
  collect:
    cmd: python -m pipeline.collect --out data/grasps.zarr --metrics reports/collect/metrics.json --report reports/collect
    deps:
      - pipeline/collect.py
      - epg/sim
      - epg/data
    params:
      - profile
      - profiles
      - sim
      - collect
    outs:
      - data/grasps.zarr:
          persist: true    # so that a killed run resumes; the store itself restarts when the settings change
      - reports/collect/README.md:
          cache: false
      - reports/collect/positive_rates.json:
          cache: false
    metrics:
      - reports/collect/metrics.json:
          cache: false
