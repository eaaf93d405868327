"""g2a: ground-to-aerial perception knowledge transfer by progressive self-distillation."""

__version__ = "0.1.0"
