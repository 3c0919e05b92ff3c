"""The decisions: chained forms, path coordinates, reference generation (pure), the strategies
(pure, one module each), the planner node and the controller node."""
