"""Numerical kernels without a robot: many small linear systems at once, Newton's method over many
samples, a pattern's rows in bounded chunks."""
