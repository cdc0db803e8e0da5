"""Sensors: ideal forms for analysis diagrams (``ideal``), realistic forms for simulation
diagrams (``realistic``: rates, latency, noise), and the estimation that turns
measurements into the controllers' state (``estimation``)."""

from .estimation import NavigationFilter, NavigationFilterConfig
from .ideal import ForceTorqueSensor, add_ft_sensor
from .realistic import (CameraPose, FtSensorConfig, GpsConfig, GpsSensor, ImuConfig, ImuSensor, JointSensorConfig,
                        JointSensors, RealisticForceTorqueSensor, SensorsConfig, VisionConfig, VisionTracker,
                        split_latency)

__all__ = ["CameraPose", "FtSensorConfig", "ForceTorqueSensor", "NavigationFilter", "NavigationFilterConfig", "GpsConfig", "GpsSensor",
           "ImuConfig", "ImuSensor", "JointSensorConfig", "JointSensors", "RealisticForceTorqueSensor",
           "SensorsConfig", "VisionConfig", "VisionTracker", "add_ft_sensor", "split_latency"]
