"""The spatial model's scenario keys (MODEL.md §11.4), their packing, and the refusal of a
spatial scenario by every backend that lacks the SPATIAL capability."""
