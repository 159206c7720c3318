"""Pictures of plans and missions: static plots (PNG/SVG), the mission GIF and the self-contained HTML
viewer (docs/plotting.md). An edge package: it reads scenarios, plans and mission results and draws
them; nothing in the pipeline imports it. matplotlib runs with the Agg backend (no GUI)."""
