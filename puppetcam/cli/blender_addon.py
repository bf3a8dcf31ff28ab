"""``puppetcam blender-addon``: the Blender add-on (integrations/blender/puppetcam_live) as a zip to install."""

from __future__ import annotations


def register(sub):
    p = sub.add_parser(
        "blender-addon", help="write the Blender add-on that receives the live pose stream, as an installable zip",
        description="Writes the puppetcam live add-on for Blender 4.2 and newer (Edit > Preferences > Get Extensions "
                    "> Install from Disk, or drag the zip into Blender). --layout legacy nests it in a folder, for "
                    "Preferences > Add-ons > Install in older Blenders. Then stream with 'puppetcam replay ... "
                    "--stream 9350' or 'puppetcam app --stream 9350' and press Connect in the 3D view's sidebar "
                    "(N) > Puppetcam. See docs/stream.md.")
    p.add_argument("--out", required=True, metavar="FILE.zip", help="the zip to write")
    p.add_argument("--layout", choices=["extension", "legacy"], default="extension",
                   help="extension: files at the zip's top (Blender 4.2+); legacy: in a puppetcam_live/ folder")
    p.set_defaults(func=run)


def run(args):
    from ..stream.addon import build_addon_zip

    path = build_addon_zip(args.out, layout=args.layout)
    print(f"wrote {path}: install it in Blender (Edit > Preferences > Get Extensions > Install from Disk)")
    return 0
