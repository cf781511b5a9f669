"""UC2017 data layer: loaders, data discovery, download, synthetic dynamic gestures. No ROS import."""
