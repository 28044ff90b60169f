"""The co-simulation master algorithm (talks to models only through FMI).

Filled by the orchestrator issue; it must never import ``cosim``'s model code.
"""
