"""What a trained model does: success rates (``evaluation``), diversity probes (``diversity``), training callbacks."""
