"""Output of the pipeline: pictures of the fit (overlay), and the animation as BVH, glTF and JSON/CSV tables.

write_bvh     a timeline as a BVH motion file (Blender: File > Import > Motion Capture)
write_gltf    a timeline as a glTF 2.0 skinned animation (.gltf with the buffer embedded, or .glb)
write_json    a timeline sampled at a frame rate, as a JSON table of every degree of freedom
write_csv     the same table as CSV
draw_fit      one camera's image with the measured markers and the fitted model drawn on it
OverlayVideo  per camera a video of the fit, written while a replay runs (``replay(on_frame=video.add)``)
fit_plot      the RMS and iterations per frame as an image; ``write_png`` saves it

The builders beside the writers (``bvh_document``/``format_bvh``, ``gltf_asset``/``glb_bytes``,
``frame_table``/``table_json``/``table_csv``) give the file's contents without writing it. Each name is
imported on first use (the writers need numpy, the overlays OpenCV).
"""

from .._lazy import attach

__getattr__, __dir__, __all__ = attach(
    __name__,
    names={
        ".bvh": ["BvhDocument", "bvh_document", "format_bvh", "write_bvh"],
        ".gltf": ["GltfAsset", "glb_bytes", "gltf_asset", "write_gltf"],
        ".tables": ["FrameTable", "frame_table", "table_csv", "table_json", "write_csv", "write_json"],
        ".overlay": ["OverlayVideo", "draw_fit"],
        ".plot": ["fit_plot", "write_png"],
    },
)
