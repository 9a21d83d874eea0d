"""Real-hand conditions: sensors and their noise, delay and quantisation."""
