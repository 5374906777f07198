#!/usr/bin/env python3
"""VTK's vtkFixedPointVolumeRayCastMapper (or, with --mapper gpu, vtkGPUVolumeRayCastMapper
on Mesa's llvmpipe) on the same work as `dvrlab render`: a raw float32
volume of s in [0, 1] (written by `dvrlab volume`), a 512x512 offscreen window (EGL on
Mesa), the camera on the (1,1,1) diagonal with VTK's ResetCamera (30 degree view angle,
the bounding sphere fitted), a sample distance of half a voxel with automatic adjustment
off, the ramp TF (opacity 0 at s = 0.3 rising to 1 at 0.7, grey colour s), opacity unit
distance one voxel, and a fixed thread count. Renders one warm-up frame and N timed ones,
prints `median <ms> ms`, and saves the last frame as a PNG. The GPU mapper's frames are
timed to completion (WaitForCompletion), not to submission."""
import argparse
import os
import statistics
import time

os.environ.setdefault("VTK_DEFAULT_OPENGL_WINDOW", "vtkEGLRenderWindow")
import vtk  # noqa: E402

p = argparse.ArgumentParser()
p.add_argument("--raw", required=True)
p.add_argument("--dims", required=True, help="X,Y,Z")
p.add_argument("--spacing", default="1,1,1")
p.add_argument("--mode", choices=["composite", "phong", "mip"], default="composite")
p.add_argument("--frames", type=int, default=5)
p.add_argument("--threads", type=int, default=2)
p.add_argument("--size", type=int, default=512)
p.add_argument("--out", required=True)
p.add_argument("--mapper", choices=["fixed-point", "gpu"], default="fixed-point")
p.add_argument("--phong", default="0.3,0.7,0.28,20",
               help="ambient, diffuse, specular, specular power (VTK's terms)")
a = p.parse_args()
dims = [int(v) for v in a.dims.split(",")]
spacing = [float(v) for v in a.spacing.split(",")]

reader = vtk.vtkImageReader2()
reader.SetFileName(a.raw)
reader.SetFileDimensionality(3)
reader.SetDataExtent(0, dims[0] - 1, 0, dims[1] - 1, 0, dims[2] - 1)
reader.SetDataSpacing(*spacing)
reader.SetDataOrigin(0, 0, 0)
reader.SetDataScalarTypeToFloat()
reader.SetDataByteOrderToLittleEndian()
# Rows in file order (y up): without this VTK flips y, as for images stored top row first.
reader.FileLowerLeftOn()
reader.Update()

colour = vtk.vtkColorTransferFunction()
colour.AddRGBPoint(0.0, 0.0, 0.0, 0.0)
colour.AddRGBPoint(1.0, 1.0, 1.0, 1.0)
opacity = vtk.vtkPiecewiseFunction()
opacity.AddPoint(0.0, 0.0)
opacity.AddPoint(0.3, 0.0)
opacity.AddPoint(0.7, 1.0)
opacity.AddPoint(1.0, 1.0)
prop = vtk.vtkVolumeProperty()
prop.SetColor(colour)
prop.SetScalarOpacity(opacity)
prop.SetInterpolationTypeToLinear()
prop.SetScalarOpacityUnitDistance(min(spacing))
if a.mode == "phong":
    # run.sh gives both tools the same terms: VTK's ambient is dvrlab's I_a·k_d, its diffuse
    # I_p·k_d, its specular I_p·k_s (I_p = 1 − I_a); a headlight on both sides.
    ambient, diffuse, specular, power = (float(v) for v in a.phong.split(","))
    prop.ShadeOn()
    prop.SetAmbient(ambient)
    prop.SetDiffuse(diffuse)
    prop.SetSpecular(specular)
    prop.SetSpecularPower(power)

if a.mapper == "gpu":
    mapper = vtk.vtkGPUVolumeRayCastMapper()
    mapper.SetInputConnection(reader.GetOutputPort())
    mapper.SetSampleDistance(0.5 * min(spacing))
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetImageSampleDistance(1.0)
    mapper.LockSampleDistanceToInputSpacingOff()
else:
    mapper = vtk.vtkFixedPointVolumeRayCastMapper()
    mapper.SetInputConnection(reader.GetOutputPort())
    mapper.SetNumberOfThreads(a.threads)
    mapper.SetSampleDistance(0.5 * min(spacing))
    mapper.SetInteractiveSampleDistance(0.5 * min(spacing))
    mapper.AutoAdjustSampleDistancesOff()
    mapper.SetImageSampleDistance(1.0)
    mapper.SetMinimumImageSampleDistance(1.0)
    mapper.SetMaximumImageSampleDistance(1.0)
    mapper.LockSampleDistanceToInputSpacingOff()
if a.mode == "mip":
    mapper.SetBlendModeToMaximumIntensity()
else:
    mapper.SetBlendModeToComposite()

volume = vtk.vtkVolume()
volume.SetMapper(mapper)
volume.SetProperty(prop)
ren = vtk.vtkRenderer()
ren.SetBackground(0, 0, 0)
ren.AddVolume(volume)
win = vtk.vtkRenderWindow()
win.SetOffScreenRendering(1)
win.SetSize(a.size, a.size)
win.AddRenderer(ren)
bounds = volume.GetBounds()
centre = [(bounds[0] + bounds[1]) / 2, (bounds[2] + bounds[3]) / 2, (bounds[4] + bounds[5]) / 2]
cam = ren.GetActiveCamera()
cam.SetFocalPoint(*centre)
cam.SetPosition(centre[0] + 1, centre[1] + 1, centre[2] + 1)
cam.SetViewUp(0, 0, 1)
cam.SetViewAngle(30)
ren.ResetCamera()
ren.ResetCameraClippingRange()

times = []
for i in range(a.frames + 1):
    volume.Modified()  # no cached image: every frame casts its rays again
    t = time.perf_counter()
    win.Render()
    if a.mapper == "gpu":
        win.WaitForCompletion()
    times.append((time.perf_counter() - t) * 1e3)
times = times[1:]
grab = vtk.vtkWindowToImageFilter()
grab.SetInput(win)
grab.ReadFrontBufferOff()
grab.Update()
png = vtk.vtkPNGWriter()
png.SetFileName(a.out)
png.SetInputConnection(grab.GetOutputPort())
png.Write()
print(f"median {statistics.median(times):.3f} ms ({a.frames} frames, {a.threads} threads, {a.mapper} mapper, VTK {vtk.vtkVersion.GetVTKVersion()})")
