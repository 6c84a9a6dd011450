"""toonrig's pipeline: SVG in, correspondence, handles, weights, in-betweens out. No Qt here."""
