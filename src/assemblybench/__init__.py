"""AssemblyBench: assemblies, manuals, the AssemblyDyno model and physics-aware evaluation."""

__version__ = "0.1.0"
