"""UC2017 data layer: loaders, data discovery, download, synthetic gestures, fallback. No ROS import.

- uc2017: load_static / load_dynamic / save_dynamic, StaticSet, DynamicSet, UC2017Error
- locate: find_data_dir, static_file, dynamic_file, cache_dir
- fetch: download of the public release with a SHA-256 manifest
- synthetic: SYNTHETIC DG1-DG10 generator (params/dg10_gestures.yaml)
- synthetic_static: SYNTHETIC SG1-SG24 generator (params/sg24_synthetic.yaml), no real data needed
- sources: static_data, the UC2017-or-SYNTHETIC fallback used by compose and train

See docs/data.md for the verified channel layout and units.
"""
