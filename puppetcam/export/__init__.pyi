# The names puppetcam/export/__init__.py imports on first use, for type checkers and IDEs
# (tests/test_public_api.py checks that they and the package's __all__ agree).

from .bvh import (BvhDocument as BvhDocument, bvh_document as bvh_document, format_bvh as format_bvh,
                  write_bvh as write_bvh)
from .gltf import GltfAsset as GltfAsset, glb_bytes as glb_bytes, gltf_asset as gltf_asset, write_gltf as write_gltf
from .overlay import OverlayVideo as OverlayVideo, draw_fit as draw_fit
from .plot import fit_plot as fit_plot, write_png as write_png
from .tables import (FrameTable as FrameTable, frame_table as frame_table, table_csv as table_csv,
                     table_json as table_json, write_csv as write_csv, write_json as write_json)

__all__: list[str]
