"""Path planning on the mapped grid: inflation, the wavefront of Algorithm 3, descent, pruning."""
