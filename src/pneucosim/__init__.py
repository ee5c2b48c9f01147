"""pneucosim: FMI co-simulation of sampled-data sliding mode control of a pneumatic servo."""
__version__ = "0.1.0"
