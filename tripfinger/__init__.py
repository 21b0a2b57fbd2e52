"""tripfinger: blind grasping with a triple robotic fingers hand (Tahara, Arimoto, Yoshida)."""
__version__ = "0.1.0"
