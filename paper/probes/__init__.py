"""Diagnostic probes of trained runs and decoders (ceiling, critic, latent usage)."""
