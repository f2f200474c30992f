"""The networks, the LightningModule that trains them, and loading checkpoints."""
